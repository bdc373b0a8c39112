//! finken-sim (in progress).
