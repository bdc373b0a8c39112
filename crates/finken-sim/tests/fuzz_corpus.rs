//! The fuzzers' corpus (fuzz/corpus, committed), replayed through the same checks the fuzz
//! targets run: every input is refused with a located error or accepted, never a panic;
//! finken-core's outputs stay finite and bounded.

use std::path::Path;

fn replay(target: &str, check: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for path in &entries {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let outcome = std::panic::catch_unwind(|| check(&bytes));
        assert!(outcome.is_ok(), "{} fails its check", path.display());
    }
    entries.len()
}

#[test]
fn the_scenario_corpus_replays() {
    assert!(replay("scenario", finken_sim::fuzzing::scenario) >= 15);
}

#[test]
fn the_arena_corpus_replays() {
    assert!(replay("arena", finken_sim::fuzzing::arena) >= 3);
}

#[test]
fn the_core_corpus_replays() {
    assert!(replay("core", finken_sim::fuzzing::core) >= 2);
}
