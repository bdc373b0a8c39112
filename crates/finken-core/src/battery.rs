//! The firmware's battery compensation of thrust (firmware-facts).
//!
//! Between 10.5 V and 12.1 V: `p = 1 - V / 12.1` and the thrust is multiplied by
//! `1 + 37.854887 p^3 - 8.288718 p^2 + 2.542685 p + 0.049967`. Voltages outside the range are
//! clamped to it.

use crate::height::{THRUST_MAX, THRUST_MIN};
use crate::num::clamp_nan;

/// Lowest voltage of the compensation range.
pub const V_MIN: f32 = 10.5;
/// Highest voltage of the compensation range (full 3-cell LiPo).
pub const V_MAX: f32 = 12.1;

/// The thrust factor at battery voltage `volts` (NaN counts as full).
pub fn compensation_factor(volts: f32) -> f32 {
    let v = clamp_nan(volts, V_MIN, V_MAX, V_MAX);
    let p = 1.0 - v / V_MAX;
    1.0 + 37.854_887 * p * p * p - 8.288_718 * p * p + 2.542_685 * p + 0.049_967
}

/// `thrust` compensated for `volts`, clamped to the thrust range [0.25, 1.0].
pub fn compensate(thrust: f32, volts: f32) -> f32 {
    clamp_nan(
        thrust * compensation_factor(volts),
        THRUST_MIN,
        THRUST_MAX,
        THRUST_MIN,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomial_by_hand() {
        // full battery: p = 0, factor = 1.049967
        assert!((compensation_factor(12.1) - 1.049967).abs() < 1e-6);
        // 11.0 V: p = 1 - 11/12.1 = 0.0909091
        // 37.854887 p^3 = 0.0284410, -8.288718 p^2 = -0.0685018, 2.542685 p = 0.2311532
        let f = compensation_factor(11.0);
        assert!(
            (f - (1.0 + 0.0284410 - 0.0685018 + 0.2311532 + 0.049967)).abs() < 1e-5,
            "{f}"
        );
        // below the range: clamped to 10.5 V
        assert_eq!(compensation_factor(9.0), compensation_factor(10.5));
        assert_eq!(compensate(0.99, 10.5), 1.0);
    }
}
