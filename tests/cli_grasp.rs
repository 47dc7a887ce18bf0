//! `dexmanip grasp`, `--help` and `--version` as a user runs them.

use crate::common;

use common::dexmanip;

#[test]
fn grasp_json_answers_eq_7() {
    let out = dexmanip(&[
        "grasp",
        "--contacts",
        "0,0,0.1; 0.06,0,0.1; 0.03,-0.05,0.1",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let get = |k: &str, i: usize| v[k][i].as_f64().expect("number");
    let expect = [
        ("origin", [0.03, -0.05 / 3.0, 0.1]),
        ("x_axis", [1.0, 0.0, 0.0]),
        ("y_axis", [0.0, 1.0, 0.0]),
        ("z_axis", [0.0, 0.0, 1.0]),
        (
            "triangle",
            [
                0.06,
                (0.03f64.powi(2) + 0.05f64.powi(2)).sqrt(),
                (0.03f64.powi(2) + 0.05f64.powi(2)).sqrt(),
            ],
        ),
    ];
    for (key, want) in expect {
        for (i, w) in want.iter().enumerate() {
            assert!(
                (get(key, i) - w).abs() < 1e-12,
                "{key}[{i}] = {} vs {w}",
                get(key, i)
            );
        }
    }
    // Isosceles triangle with base 6 cm and height 5 cm: R = s² / (2h), s² = 0.0034.
    let r = v["virtual_radius"].as_f64().expect("number");
    assert!((r - 0.0034 / 0.1).abs() < 1e-12, "{r}");
}

#[test]
fn grasp_text_names_every_quantity() {
    let out = dexmanip(&["grasp", "--contacts", "0,0,0.1;0.06,0,0.1;0.03,-0.05,0.1"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for word in [
        "origin",
        "g_x",
        "g_y",
        "g_z",
        "t_12",
        "virtual radius",
        "3.40 cm",
    ] {
        assert!(text.contains(word), "missing {word:?} in\n{text}");
    }
}

#[test]
fn bad_contacts_exit_2_with_a_message() {
    let cases = [
        ("0,0,0;1,0,0", "three points"),
        ("0,0,0;1,0;0,1,0", "contact p2 needs three coordinates"),
        ("0,0,0;1,0,0;0,x,0", "contact p3 coordinate y"),
        ("0,0,0;1,0,0;2,0,0", "collinear"),
        ("0,0,0;0,0,0;0,1,0", "coincide"),
        ("0,0,0;1,0,0;0,inf,0", "non-finite"),
        ("0,0,0;1,0,0;NaN,1,0", "non-finite"),
    ];
    for (contacts, message) in cases {
        let out = dexmanip(&["grasp", "--contacts", contacts]);
        assert_eq!(out.status.code(), Some(2), "{contacts}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(message), "{contacts}: {err}");
        assert!(!err.contains("panicked"), "{contacts}: {err}");
        assert!(out.stdout.is_empty());
    }
    // Missing argument: clap's usage error, also exit 2.
    assert_eq!(dexmanip(&["grasp"]).status.code(), Some(2));
}

#[test]
fn help_and_version() {
    let out = dexmanip(&["--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("grasp"));
    let out = dexmanip(&["--version"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains(env!("CARGO_PKG_VERSION")));
}
