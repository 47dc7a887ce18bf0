//! Peer check: our equilibria and validity verdicts against scipy's SLSQP on 200 exported
//! problems (125 square Model O problems, 50 three-joint problems whose freedom the energy
//! decides, 25 Model O problems with slack-able tendons), each solved from the same start.

use underactuated_energy::peer::peer_problems;

#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn equilibria_match_slsqp() {
    let problems = peer_problems(200, 2024).expect("built-in models give random grasps");
    let input = serde_json::json!({ "mode": "check", "problems": problems });
    let answer = dexmanip::peers::run_json("energy_slsqp.py", &input).expect("scipy peer runs");
    let results = answer["results"].as_array().expect("results");
    assert_eq!(results.len(), problems.len());
    let (mut worst, mut freedom, mut invalid) = (0.0f64, 0, 0);
    let (mut slack_problems, mut slack) = (0, 0);
    // Model O problems failing a check that uses the contact normals (the object's normals,
    // carried from the start grasp).
    let mut normal_checks = 0;
    for (i, (p, r)) in problems.iter().zip(results).enumerate() {
        // SLSQP may stop on "iteration limit" or "positive directional derivative" at a point
        // that is already exact (a square problem has nothing left to minimise): judge it by
        // its constraint residual and q, not by its flag.
        let residual = r["residual"].as_f64().expect("number");
        assert!(
            residual <= 1e-9,
            "problem {i}: SLSQP residual {residual:e}: {r}"
        );
        let q: Vec<f64> = r["q"]
            .as_array()
            .expect("q")
            .iter()
            .map(|v| v.as_f64().expect("number"))
            .collect();
        assert_eq!(q.len(), p.solution.len());
        let err = q
            .iter()
            .zip(&p.solution)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            err <= 1e-6,
            "problem {i} ({}): |q_scipy - q_ours| = {err:e} rad",
            p.kind
        );
        worst = worst.max(err);
        let valid = r["valid"].as_bool().expect("bool");
        assert_eq!(
            valid, p.valid,
            "problem {i} ({}): scipy says {:?}, we say {:?}",
            p.kind, r["failure"], p.failure
        );
        if !p.valid {
            invalid += 1;
            normal_checks += usize::from(
                p.kind.starts_with("model_o")
                    && matches!(
                        p.failure.as_deref(),
                        Some("OutsideFrictionCone" | "NotPressing")
                    ),
            );
            assert_eq!(r["failure"].as_str(), p.failure.as_deref(), "problem {i}");
        }
        freedom += usize::from(p.kind == "three_joint");
        if p.slack_tendons {
            slack_problems += 1;
            let taut: Vec<bool> = r["taut"]
                .as_array()
                .expect("taut")
                .iter()
                .map(|v| v.as_bool().expect("bool"))
                .collect();
            assert_eq!(taut, p.taut.to_vec(), "problem {i}: taut tendons");
            slack += p.taut.iter().filter(|t| !**t).count();
        }
    }
    assert_eq!(freedom, 50);
    assert_eq!(slack_problems, 25);
    // Some tendons did go slack, so the complementarity path is compared too.
    assert!(slack > 0, "no slack tendon among the slack-able problems");
    // Both verdicts occur, so the comparison of verdicts is not vacuous.
    assert!(invalid > 0 && invalid < problems.len(), "{invalid} invalid");
    assert!(
        normal_checks > 0,
        "no Model O problem fails a contact-normal check"
    );
    eprintln!(
        "worst |Δq| = {worst:e} rad over {} problems, {invalid} invalid ({normal_checks} Model O \
         on a contact-normal check), {slack} slack tendons",
        problems.len()
    );
}
