//! Small numeric helpers that keep every output finite and bounded.

/// `x` if it is finite, otherwise `fallback`.
#[inline]
pub fn finite_or(x: f32, fallback: f32) -> f32 {
    if x.is_finite() { x } else { fallback }
}

/// Clamps `x` to `[lo, hi]`; NaN maps to `nan_to` (which is clamped too). Infinities clamp
/// to the nearer bound.
#[inline]
pub fn clamp_nan(x: f32, lo: f32, hi: f32, nan_to: f32) -> f32 {
    let x = if x.is_nan() { nan_to } else { x };
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// Clamps `x` to `[-limit, limit]`; NaN maps to 0.
#[inline]
pub fn clamp_sym(x: f32, limit: f32) -> f32 {
    clamp_nan(x, -limit, limit, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_and_replaces_nan() {
        assert_eq!(clamp_nan(f32::NAN, 0.0, 1.0, 0.5), 0.5);
        assert_eq!(clamp_nan(f32::INFINITY, 0.0, 1.0, 0.5), 1.0);
        assert_eq!(clamp_nan(f32::NEG_INFINITY, 0.0, 1.0, 0.5), 0.0);
        assert_eq!(clamp_sym(-3.0, 2.0), -2.0);
        assert_eq!(finite_or(f32::NAN, 7.0), 7.0);
        assert_eq!(finite_or(3.0, 7.0), 3.0);
    }
}
