//! Bad input gets a clear error naming the file, line and field, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

use finken_sim::builtin::load_text;

const GOOD: &str = r#"name = "ok"
arena = "finken-lab"
duration_s = 10.0
[[copters]]
id = "a"
position = [1.0, 1.0]
[[copters]]
id = "b"
position = [3.0, 1.0]
"#;

/// Replaces `from` by `to` in the good scenario and returns the error's
/// (line, field, message).
fn error_of(from: &str, to: &str) -> (usize, String, String) {
    assert!(GOOD.contains(from), "{from}");
    let text = GOOD.replacen(from, to, 1);
    let e = load_text(&text, Path::new("bad.toml")).expect_err("accepted a bad scenario");
    assert_eq!(e.location.file, Path::new("bad.toml"));
    (e.location.line, e.field, e.message)
}

#[test]
fn the_good_scenario_is_good() {
    load_text(GOOD, Path::new("good.toml")).unwrap();
}

#[test]
fn unknown_keys_are_rejected() {
    let (line, field, msg) = error_of("id = \"b\"", "id = \"b\"\npositon = [1.0, 2.0]");
    assert_eq!((line, field.as_str()), (9, "copters[1].positon"));
    assert!(
        msg.contains("unknown field") && msg.contains("position"),
        "{msg}"
    );
}

#[test]
fn wrong_types_and_missing_fields() {
    let (line, field, msg) = error_of("duration_s = 10.0", "duration_s = \"long\"");
    assert_eq!((line, field.as_str()), (3, "duration_s"));
    assert!(msg.contains("invalid type"), "{msg}");
    let (_, _, msg) = error_of("duration_s = 10.0\n", "");
    assert!(msg.contains("missing field `duration_s`"), "{msg}");
}

#[test]
fn a_copter_outside_the_arena() {
    let (line, field, msg) = error_of("position = [3.0, 1.0]", "position = [4.5, 1.0]");
    assert_eq!((line, field.as_str()), (9, "copters[1].position"));
    assert!(msg.contains("outside the 4 x 3 x 3.5 m arena"), "{msg}");
}

#[test]
fn impossible_values() {
    let (line, field, msg) = error_of("id = \"b\"", "id = \"b\"\nmass_kg = -0.35");
    assert_eq!((line, field.as_str()), (9, "copters[1].mass_kg"));
    assert!(msg.contains("mass"), "{msg}");
    let (line, field, msg) = error_of("duration_s = 10.0", "duration_s = 10.0\nphysics_hz = 0");
    assert_eq!((line, field.as_str()), (4, "physics_hz"));
    assert!(msg.contains("between 50 and 10 000 Hz"), "{msg}");
    let (_, field, _) = error_of("duration_s = 10.0", "duration_s = -1.0");
    assert_eq!(field, "duration_s");
    let (_, field, msg) = error_of("id = \"b\"", "id = \"a\"");
    assert_eq!(field, "copters[1].id");
    assert!(msg.contains("already the id of copters[0]"), "{msg}");
    let (_, field, msg) = error_of("position = [3.0, 1.0]", "position = [1.1, 1.0]");
    assert_eq!(field, "copters[1].position");
    assert!(msg.contains("overlaps copters[0]"), "{msg}");
    let (line, field, msg) = error_of(
        "id = \"b\"",
        "id = \"b\"\nschedule = { kind = \"lattice\", slot_ms = 50, jitter_ms = 20 }",
    );
    assert_eq!((line, field.as_str()), (9, "copters[1].schedule.jitter_ms"));
    assert!(msg.contains("listening window"), "{msg}");
    let (_, field, msg) = error_of(
        "id = \"b\"",
        "id = \"b\"\nbehaviour = { kind = \"paper\", c = -1.0 }",
    );
    assert_eq!(field, "copters[1].behaviour.c");
    assert!(msg.contains("greater than 0"), "{msg}");
    let (_, field, _) = error_of("id = \"b\"", "id = \"b\"\nmode = \"mixed_manual\"");
    assert_eq!(field, "copters[1].mode");
}

#[test]
fn unknown_arenas_and_bad_arena_files() {
    let (_, field, msg) = error_of("arena = \"finken-lab\"", "arena = \"no-such-arena.toml\"");
    assert_eq!(field, "arena");
    assert!(
        msg.contains("cannot read the arena file") && msg.contains("finken-lab"),
        "{msg}"
    );
    let (_, field, msg) = error_of(
        "arena = \"finken-lab\"",
        "arena = { name = \"tiny\", size = [0.1, 3.0, 3.0] }",
    );
    assert_eq!(field, "arena.size");
    assert!(msg.contains("between 0.3 m and 10 km"), "{msg}");
}

#[test]
fn the_command_line_reports_errors_without_a_backtrace() {
    let dir = std::env::temp_dir().join(format!("finken-inputs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        GOOD.replace("position = [3.0, 1.0]", "position = [3.0, 9.0]"),
    )
    .unwrap();
    let exe = env!("CARGO_BIN_EXE_finken");
    let out = Command::new(exe).arg("check").arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("bad.toml:9:1: `copters[1].position`"), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
    let out = Command::new(exe)
        .args(["run", "no-such-scenario"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("no built-in scenario or file named `no-such-scenario`")
            && err.contains("sim-2"),
        "{err}"
    );
    let good = dir.join("good.toml");
    std::fs::write(&good, GOOD).unwrap();
    let out = Command::new(exe).arg("check").arg(&good).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("is valid"));
    // the scaling case: `finken run hall --copters N`
    let out = Command::new(exe)
        .args([
            "run",
            "hall",
            "--copters",
            "4",
            "--duration",
            "0.5",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8_lossy(&out.stdout);
    assert_eq!(summary.matches("\"id\"").count(), 4, "{summary}");
    let out = Command::new(exe)
        .args(["run", "sim-1", "--copters", "4"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_telemetry_settings_name_their_field() {
    let tele = "duration_s = 10.0\n[telemetry]\ntx_buffer_bytes = 16\n";
    let (line, field, msg) = error_of("duration_s = 10.0\n", tele);
    assert_eq!((line, field.as_str()), (5, "telemetry.tx_buffer_bytes"));
    assert!(msg.contains("largest message"), "{msg}");
    let tele =
        "duration_s = 10.0\n[telemetry]\nmessages = [{ message = \"ATTITUDE\", period_s = 0.0 }]\n";
    let (line, field, _) = error_of("duration_s = 10.0\n", tele);
    assert_eq!(
        (line, field.as_str()),
        (5, "telemetry.messages[0].period_s")
    );
    let tele =
        "duration_s = 10.0\n[telemetry]\nmessages = [{ message = \"GPS\", period_s = 1.0 }]\n";
    let (line, _, msg) = error_of("duration_s = 10.0\n", tele);
    assert_eq!(line, 5);
    assert!(msg.contains("FINKEN_SENSOR_MODEL"), "{msg}");
}

#[test]
fn bad_faults_name_their_field() {
    let fault = |body: &str| format!("duration_s = 10.0\n[[faults]]\n{body}\n");
    let (line, field, msg) = error_of(
        "duration_s = 10.0\n",
        &fault("kind = \"sonar_zero\"\ncopter = \"a\"\nat_s = 1.0"),
    );
    assert_eq!((line, field.as_str()), (4, "faults[0].sonar")); // the [[faults]] table: no `sonar` in it
    assert!(msg.contains("needs `sonar`"), "{msg}");
    let (line, field, msg) = error_of(
        "duration_s = 10.0\n",
        &fault("kind = \"ir_failure\"\ncopter = \"z\"\nat_s = 1.0"),
    );
    assert_eq!((line, field.as_str()), (6, "faults[0].copter"));
    assert!(msg.contains("no copter `z`"), "{msg}");
    let (line, _, msg) = error_of(
        "duration_s = 10.0\n",
        &fault("kind = \"meteor\"\ncopter = \"a\"\nat_s = 1.0"),
    );
    assert_eq!(line, 5);
    assert!(msg.contains("sonar_dropout"), "{msg}");
    let (_, field, _) = error_of(
        "duration_s = 10.0\n",
        &fault("kind = \"battery_sag\"\ncopter = \"a\"\nat_s = 1.0\nvolts = 3.0"),
    );
    assert_eq!(field, "faults[0].volts");
}
