//! The log and the report: records read back as written, bad logs name their line, version 1
//! logs still read, the schema in `docs/run-log.md` names every field the code writes, and the
//! report scores letters from typed records.

use hand_runner::log::{
    End, EndKind, Event, Goal, Header, Iteration, LogError, LogWriter, Record, RunEvent, RunLog,
    TaskInfo, WaypointEnd,
};
use hand_runner::report::RunReport;
use pom_control::{Mode, TerminationKind};

fn header() -> Header {
    Header {
        version: hand_runner::log::LOG_VERSION,
        program: "test".into(),
        started_unix: 0.0,
        task: TaskInfo {
            kind: "write".into(),
            description: "C".into(),
            triangle_sides: [0.075, 0.08, 0.078],
            pom_height: 0.075,
        },
        map: serde_json::Value::Null,
        hand: serde_json::Value::Null,
        tracker: serde_json::Value::Null,
        settings: serde_json::Value::Null,
    }
}

fn iteration(t: f64, goal: usize, i: usize, pom: [f64; 3], late: bool) -> Iteration {
    Iteration {
        t,
        goal,
        i,
        a: None,
        a_dot_requested: None,
        a_dot_sent: None,
        x: [0.0; 6],
        triangle: [0.075, 0.08, 0.078],
        pom,
        goal_position: [0.0; 3],
        distance: 0.0,
        quality: None,
        mode: None,
        late,
        work_s: 0.004,
        sim_s: 0.0,
        bus_s: 0.002,
        track_s: 0.001,
        map_s: 0.0001,
    }
}

fn end(reason: &str) -> End {
    End {
        t: 1.0,
        reason: reason.into(),
        kind: EndKind::Completed,
        phase: None,
        iterations: 3,
        late: 1,
        reached: 2,
        attempted: 2,
        released: true,
        torque_off: true,
        stop_errors: Vec::new(),
    }
}

#[test]
fn a_log_reads_back_and_is_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("run.jsonl");
    let mut w = LogWriter::create(&p).unwrap();
    let records = [
        Record::Event(Event {
            t: 0.1,
            event: RunEvent::Homed,
        }),
        Record::Iteration(iteration(0.2, 0, 0, [0.0, 0.0, 0.1], false)),
        Record::End(end("completed")),
    ];
    w.write(&Record::Header(header())).unwrap();
    for r in &records {
        w.write(r).unwrap();
    }
    drop(w);
    let log = RunLog::read(&p).unwrap();
    assert_eq!(log.header, header());
    assert_eq!(log.records, records);
    assert_eq!(log.end().unwrap().reason, "completed");
    let before = std::fs::read(&p).unwrap();
    assert!(matches!(LogWriter::create(&p), Err(LogError::Exists(_))));
    assert_eq!(
        std::fs::read(&p).unwrap(),
        before,
        "the old log is untouched"
    );
}

#[test]
fn bad_logs_name_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.jsonl");
    let head = serde_json::to_string(&Record::Header(header())).unwrap();
    for (text, line) in [
        (String::new(), 1),
        ("{\"type\":\"end\"}\n".to_owned(), 1),
        (format!("{head}\nnot json\n"), 2),
        (format!("{head}\n{head}\n"), 2),
        (format!("{head}\n{{\"type\":\"iteration\",\"t\":1}}\n"), 2),
    ] {
        std::fs::write(&p, &text).unwrap();
        match RunLog::read(&p) {
            Err(LogError::Bad { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
            other => panic!("{text:?}: {other:?}"),
        }
    }
    let mut newer = header();
    newer.version += 1;
    std::fs::write(&p, serde_json::to_string(&Record::Header(newer)).unwrap()).unwrap();
    assert!(matches!(RunLog::read(&p), Err(LogError::Bad { .. })));
}

#[test]
fn the_report_scores_letters_and_leaves_returns_out() {
    let goals = vec![
        Goal {
            segment: "A".into(),
            index: 0,
            position: [0.0, 0.0, 0.1],
            change_before: false,
        },
        Goal {
            segment: "A".into(),
            index: 1,
            position: [0.003, 0.004, 0.1],
            change_before: false,
        },
        Goal {
            segment: "return".into(),
            index: 0,
            position: [0.0, 0.0, 0.1],
            change_before: false,
        },
    ];
    let we = |goal, error: Option<f64>, traveled, termination: TerminationKind| {
        Record::WaypointEnd(WaypointEnd {
            t: 0.5 + goal as f64,
            goal,
            error,
            iterations: 2,
            traveled,
            termination,
            message: termination.to_string(),
        })
    };
    let log = RunLog {
        header: header(),
        records: vec![
            Record::Event(Event {
                t: 0.0,
                event: RunEvent::Goals(goals),
            }),
            Record::Iteration(iteration(0.1, 0, 0, [0.0, 0.0, 0.1], false)),
            Record::Iteration(with_mode(
                iteration(0.2, 0, 1, [0.001, 0.0, 0.1], true),
                Mode::Slip,
            )),
            we(0, Some(0.001), 0.001, TerminationKind::Reached),
            Record::Iteration(iteration(0.25, 1, 0, [0.0, 0.0, 0.1], false)),
            Record::Iteration(with_mode(
                iteration(0.3, 1, 1, [0.003, 0.004, 0.1], false),
                Mode::Normal,
            )),
            we(1, Some(0.003), 0.005, TerminationKind::Reached),
            Record::Iteration(iteration(0.4, 2, 1, [0.0, 0.0, 0.1], false)),
            we(2, None, 0.005, TerminationKind::TrackerFailure),
            Record::End(end("completed")),
        ],
    };
    let r = RunReport::of(&log);
    assert_eq!(r.segments.len(), 1, "the return goal is not a segment");
    let a = &r.segments[0];
    assert_eq!(a.letter, 'A');
    assert_eq!(a.waypoints, 2);
    assert!(a.reached);
    assert!((a.ptp - 0.005).abs() < 1e-15);
    // The final POM of each goal against its waypoint (pom_control::score): 1 mm, then 0.
    assert!((a.error_mean - 0.0005).abs() < 1e-15);
    assert!((a.error_sd - 0.0005).abs() < 1e-15);
    assert!(
        (a.traveled - 0.005).abs() < 1e-15,
        "from the first waypoint on"
    );
    assert!((a.time - (1.5 - 0.1)).abs() < 1e-12);
    assert_eq!(a.path_xy.len(), 4);
    assert_eq!(r.loop_figures.iterations, 3);
    assert_eq!(r.loop_figures.late, 1);
    assert!((r.loop_figures.overhead_median_s - 0.001).abs() < 1e-12);
    // Modes are counted per run over the stepped iterations; the third was logged without one.
    let m = r.loop_figures.modes;
    assert_eq!((m.normal, m.slip, m.stuck, m.drop), (1, 1, 0, 0));
    assert_eq!(r.loop_figures.unclassified, 1);
}

fn with_mode(mut it: Iteration, mode: Mode) -> Iteration {
    it.mode = Some(mode);
    it
}

#[test]
fn a_version_2_iteration_without_a_mode_reads_and_one_with_a_mode_round_trips() {
    let line = r#"{"type":"iteration","t":1.7,"goal":0,"i":1,"a":[0.1],"a_dot_requested":[0.0],"a_dot_sent":[0.0],"x":[0.0,0.0,0.1,0.0,0.0,0.0],"triangle":[0.075,0.08,0.078],"pom":[0.0,0.0,0.175],"goal_position":[0.0,0.0,0.175],"distance":0.001,"quality":null,"late":false,"work_s":0.0,"sim_s":0.0,"bus_s":0.0,"track_s":0.0,"map_s":0.0}"#;
    let Record::Iteration(it) = serde_json::from_str::<Record>(line).unwrap() else {
        panic!("an iteration")
    };
    assert_eq!(it.mode, None);
    // Written without a mode, the line has no `mode` key (as before the field existed).
    let again = serde_json::to_value(Record::Iteration(it.clone())).unwrap();
    assert!(again.get("mode").is_none());
    let stuck = with_mode(it, Mode::Stuck);
    let v = serde_json::to_value(Record::Iteration(stuck.clone())).unwrap();
    assert_eq!(v["mode"], "stuck");
    let back: Record = serde_json::from_value(v).unwrap();
    assert_eq!(back, Record::Iteration(stuck));
}

/// A version 1 log, as the runner wrote it before it was its own crate (the root package's
/// `src/run`, `22b4f36`): every line reads into the typed records.
const VERSION_1: &str = r#"{"type":"header","version":1,"program":"dexmanip 0.1.0","started_unix":1766188800.5,"task":{"kind":"contact-change","description":"the letter C across contact changes","triangle_sides":[0.075,0.08,0.078],"pom_height":0.075},"map":{"path":"map.bin"},"hand":{"kind":"twin"},"tracker":{"kind":"twin ideal"},"settings":{"rate_hz":30.0,"form_timeout":10.0,"release_timeout":3.0,"home_pose":[0.0,0.0,0.0],"release_pose":[0.0,0.0,0.0],"dry_run":false,"object":null}}
{"type":"event","t":0.01,"what":"startup","detail":[{"id":1,"model":1020}]}
{"type":"event","t":0.2,"what":"homed","detail":null}
{"type":"event","t":1.5,"what":"grasp_formed","detail":{"triangle":[0.0751,0.0799,0.078],"x":[0.0,0.001,0.1,0.0,0.0,0.01],"pom":[0.0,0.001,0.175]}}
{"type":"event","t":1.6,"what":"goals","detail":[{"segment":"C","index":0,"position":[0.0,0.001,0.175],"change_before":false},{"segment":"C","index":1,"position":[0.003,0.001,0.175],"change_before":true}]}
{"type":"iteration","t":1.7,"goal":0,"i":0,"a":null,"a_dot_requested":null,"a_dot_sent":null,"x":[0.0,0.001,0.1,0.0,0.0,0.01],"triangle":[0.0751,0.0799,0.078],"pom":[0.0,0.001,0.175],"goal_position":[0.0,0.001,0.175],"distance":0.0001,"quality":null,"late":false,"work_s":0.0,"sim_s":0.0,"bus_s":0.0,"track_s":0.0,"map_s":0.0}
{"type":"waypoint_end","t":1.71,"goal":0,"error":0.0001,"iterations":0,"traveled":0.0,"termination":"reached","message":"reached"}
{"type":"event","t":1.8,"what":"contact_change_requested","detail":{"k":0}}
{"type":"event","t":2.8,"what":"contact_changed","detail":{"k":0,"pom_z":0.16,"goals":[{"segment":"C","index":1,"position":[0.003,0.001,0.16],"change_before":true}]}}
{"type":"iteration","t":2.9,"goal":1,"i":1,"a":[0.5,0.6,0.7],"a_dot_requested":[0.01,0.0,-0.01],"a_dot_sent":[0.01,0.0,-0.01],"x":[0.0,0.001,0.09,0.0,0.0,0.01],"triangle":[0.069,0.067,0.074],"pom":[0.001,0.001,0.16],"goal_position":[0.003,0.001,0.16],"distance":0.002,"quality":[0.3,0.4],"late":true,"work_s":0.04,"sim_s":0.01,"bus_s":0.02,"track_s":0.01,"map_s":0.0002}
{"type":"waypoint_end","t":3.0,"goal":1,"error":null,"iterations":1,"traveled":0.001,"termination":"tracker failure","message":"tracker failure: stop requested"}
{"type":"event","t":3.0,"what":"stop_requested","detail":{"by":"SIGINT"}}
{"type":"end","t":3.2,"reason":"tracker: tracker failure: stop requested","kind":"tracker","iterations":1,"late":1,"reached":1,"attempted":2,"released":true,"torque_off":true,"stop_errors":[]}
"#;

#[test]
fn a_version_1_log_reads_into_the_typed_records() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v1.jsonl");
    std::fs::write(&p, VERSION_1).unwrap();
    let log = RunLog::read(&p).unwrap();
    assert_eq!(log.header.version, 1);
    let events: Vec<&RunEvent> = log.events().map(|e| &e.event).collect();
    assert!(matches!(events[0], RunEvent::Startup(v) if v[0]["id"] == 1));
    assert_eq!(*events[1], RunEvent::Homed);
    assert!(
        matches!(events[2], RunEvent::GraspFormed(g) if g.pom.map(f64::to_bits) == [0.0, 0.001, 0.175f64].map(f64::to_bits))
    );
    assert!(matches!(events[3], RunEvent::Goals(g) if g.len() == 2 && g[1].change_before));
    assert_eq!(*events[4], RunEvent::ContactChangeRequested { k: 0 });
    assert!(matches!(
        events[5],
        RunEvent::ContactChanged { k: 0, pom_z, goals } if pom_z.to_bits() == 0.16f64.to_bits() && goals.len() == 1
    ));
    // An event this version does not know is kept as it was.
    assert!(matches!(
        events[6],
        RunEvent::Other { what, detail } if what == "stop_requested" && detail["by"] == "SIGINT"
    ));
    let it: Vec<&Iteration> = log.iterations().collect();
    assert_eq!(it[1].a.as_deref(), Some(&[0.5, 0.6, 0.7][..]));
    // Logs written before the runner classified iterations have no mode.
    assert!(it.iter().all(|i| i.mode.is_none()));
    let ends: Vec<TerminationKind> = log.waypoint_ends().map(|w| w.termination).collect();
    assert_eq!(
        ends,
        [TerminationKind::Reached, TerminationKind::TrackerFailure]
    );
    let end = log.end().unwrap();
    assert_eq!((end.kind, end.phase), (EndKind::Tracker, None));
    // Written again (as version 2 writes), every record reads back the same.
    let again = dir.path().join("again.jsonl");
    let mut w = LogWriter::create(&again).unwrap();
    w.write(&Record::Header(log.header.clone())).unwrap();
    for r in &log.records {
        w.write(r).unwrap();
    }
    drop(w);
    assert_eq!(RunLog::read(&again).unwrap(), log);
    // The report reads it, its one stepped iteration unclassified.
    let r = RunReport::of(&log);
    assert_eq!(r.segments.len(), 1);
    assert_eq!(
        (r.loop_figures.modes.total(), r.loop_figures.unclassified),
        (0, 1)
    );
    assert!(!r.segments[0].reached);
}

/// One of every record and event, as the code writes them.
fn every_record() -> Vec<Record> {
    let goal = Goal {
        segment: "C".into(),
        index: 0,
        position: [0.0, 0.0, 0.1],
        change_before: true,
    };
    let events = [
        RunEvent::Startup(serde_json::json!([{"id": 1}])),
        RunEvent::Homed,
        RunEvent::GraspFormed(hand_runner::FormedGrasp {
            triangle: [0.075, 0.08, 0.078],
            x: [0.0; 6],
            pom: [0.0, 0.0, 0.1],
        }),
        RunEvent::Goals(vec![goal.clone()]),
        RunEvent::ContactChangeRequested { k: 0 },
        RunEvent::ContactChanged {
            k: 0,
            pom_z: 0.09,
            goals: vec![goal],
        },
    ];
    let mut records = vec![Record::Header(header())];
    records.extend(
        events
            .into_iter()
            .map(|event| Record::Event(Event { t: 0.5, event })),
    );
    let mut it = iteration(0.6, 0, 1, [0.0, 0.0, 0.1], true);
    it.a = Some(vec![0.1; 3]);
    it.a_dot_requested = Some(vec![0.01; 3]);
    it.a_dot_sent = Some(vec![0.01; 3]);
    it.quality = Some(vec![0.2]);
    it.mode = Some(pom_control::Mode::Slip);
    records.push(Record::Iteration(it));
    records.push(Record::WaypointEnd(WaypointEnd {
        t: 0.7,
        goal: 0,
        error: Some(0.001),
        iterations: 1,
        traveled: 0.001,
        termination: TerminationKind::Reached,
        message: "reached".into(),
    }));
    let mut e = end("interrupted during loop");
    e.kind = EndKind::Interrupted;
    e.phase = Some(hand_runner::Phase::Loop);
    e.stop_errors = vec!["x".into()];
    records.push(Record::End(e));
    records
}

fn keys(v: &serde_json::Value, out: &mut std::collections::BTreeSet<String>) {
    if let serde_json::Value::Object(m) = v {
        for (k, v) in m {
            out.insert(k.clone());
            keys(v, out);
        }
    } else if let serde_json::Value::Array(a) = v {
        a.iter().for_each(|v| keys(v, out));
    }
}

#[test]
fn the_schema_document_names_every_field_kind_and_event_the_code_writes() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/run-log.md"
    ))
    .expect("docs/run-log.md");
    let mut names = std::collections::BTreeSet::new();
    for r in every_record() {
        let v = serde_json::to_value(&r).unwrap();
        // The header's map, hand, tracker and settings are the caller's and the settings' own.
        let v = match (&r, v) {
            (Record::Header(_), serde_json::Value::Object(mut m)) => {
                for k in ["map", "hand", "tracker", "settings", "task"] {
                    names.insert(k.to_owned());
                    m.remove(k);
                }
                serde_json::Value::Object(m)
            }
            (Record::Event(e), serde_json::Value::Object(mut m)) => {
                if matches!(e.event, RunEvent::Startup(_)) {
                    m.remove("detail");
                    names.insert("detail".to_owned());
                }
                serde_json::Value::Object(m)
            }
            (_, v) => v,
        };
        keys(&v, &mut names);
        let ty = serde_json::to_value(&r).unwrap()["type"]
            .as_str()
            .unwrap()
            .to_owned();
        names.insert(ty);
    }
    keys(&serde_json::to_value(header().task).unwrap(), &mut names);
    for e in RunEvent::KNOWN {
        names.insert(e.to_owned());
    }
    for k in EndKind::ALL {
        names.insert(k.label().to_owned());
    }
    for k in TerminationKind::ALL {
        names.insert(k.label().to_owned());
    }
    for m in pom_control::Mode::ALL {
        names.insert(m.label().to_owned());
    }
    for p in [
        hand_runner::Phase::StartUp,
        hand_runner::Phase::Homing,
        hand_runner::Phase::Forming,
        hand_runner::Phase::Loop,
        hand_runner::Phase::ContactChange,
        hand_runner::Phase::Stop,
    ] {
        names.insert(
            serde_json::to_value(p)
                .unwrap()
                .as_str()
                .unwrap()
                .to_owned(),
        );
    }
    let missing: Vec<&String> = names
        .iter()
        .filter(|n| !doc.contains(&format!("`{n}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/run-log.md does not name {missing:?}"
    );
}

#[test]
fn every_record_reads_back_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("all.jsonl");
    let mut w = LogWriter::create(&p).unwrap();
    let records = every_record();
    for r in &records {
        w.write(r).unwrap();
    }
    drop(w);
    let log = RunLog::read(&p).unwrap();
    assert_eq!(log.records, records[1..]);
    // A typed event with bad data is an error naming its line, not an `Other`.
    let head = serde_json::to_string(&Record::Header(header())).unwrap();
    std::fs::write(
        &p,
        format!(
            "{head}\n{{\"type\":\"event\",\"t\":1,\"what\":\"goals\",\"detail\":{{\"k\":1}}}}\n"
        ),
    )
    .unwrap();
    assert!(matches!(
        RunLog::read(&p),
        Err(LogError::Bad { line: 2, .. })
    ));
}
