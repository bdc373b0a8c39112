//! The IR height sensor: the FINken ADC table of the Sharp GP2Y0A60SZ and its acceptance
//! window (firmware-facts, finken_ir_adc.c).
//!
//! ADC counts (12-bit) to metres, piecewise linear through
//! 800 -> 1.30, 830 -> 1.00, 900 -> 0.80, 1150 -> 0.60, 1650 -> 0.40, 2700 -> 0.20, clamped
//! outside. Only `0.2 < z < 3.0` m is accepted; otherwise the last value is held.

use crate::num::{clamp_nan, finite_or};

/// The calibration table, (ADC counts, metres), counts increasing.
pub const TABLE: [(f32, f32); 6] = [
    (800.0, 1.30),
    (830.0, 1.00),
    (900.0, 0.80),
    (1150.0, 0.60),
    (1650.0, 0.40),
    (2700.0, 0.20),
];
/// Largest ADC count (12-bit).
pub const ADC_MAX: f32 = 4095.0;
/// Lower end of the acceptance window, m (exclusive).
pub const ACCEPT_MIN: f32 = 0.2;
/// Upper end of the acceptance window, m (exclusive).
pub const ACCEPT_MAX: f32 = 3.0;
/// The firmware's read rate, Hz.
pub const READ_HZ: f32 = 30.0;

/// ADC counts to metres through the table (clamped outside it). NaN counts as 0 counts.
pub fn adc_to_metres(counts: f32) -> f32 {
    let c = clamp_nan(counts, 0.0, ADC_MAX, 0.0);
    if c <= TABLE[0].0 {
        return TABLE[0].1;
    }
    for w in TABLE.windows(2) {
        let ((c0, z0), (c1, z1)) = (w[0], w[1]);
        if c <= c1 {
            return z0 + (c - c0) / (c1 - c0) * (z1 - z0);
        }
    }
    TABLE[TABLE.len() - 1].1
}

/// Metres to the ADC counts the table maps back to that distance (the inverse of
/// [`adc_to_metres`] on [0.20, 1.30] m, clamped outside), for simulating the sensor.
pub fn metres_to_adc(z: f32) -> f32 {
    let z = clamp_nan(z, TABLE[TABLE.len() - 1].1, TABLE[0].1, TABLE[0].1);
    for w in TABLE.windows(2) {
        let ((c0, z0), (c1, z1)) = (w[0], w[1]);
        if z >= z1 {
            return c0 + (z - z0) / (z1 - z0) * (c1 - c0);
        }
    }
    TABLE[TABLE.len() - 1].0
}

/// The driver's acceptance: holds the last accepted height.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct IrHeight {
    height: f32,
}

impl IrHeight {
    /// A sensor state that reports `initial` metres until a reading is accepted.
    pub fn new(initial: f32) -> Self {
        IrHeight {
            height: clamp_nan(finite_or(initial, 0.0), 0.0, ACCEPT_MAX, 0.0),
        }
    }

    /// Converts a raw reading and returns the height in force: the new one if it lies in
    /// the acceptance window, else the last. A non-finite reading is ignored.
    pub fn push(&mut self, counts: f32) -> f32 {
        if !counts.is_finite() {
            return self.height;
        }
        let z = adc_to_metres(counts);
        if z > ACCEPT_MIN && z < ACCEPT_MAX {
            self.height = z;
        }
        self.height
    }

    /// The height in force, metres.
    pub fn height(&self) -> f32 {
        self.height
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flight_log_point() {
        // On the ground 2623 counts = 0.215 m (firmware-facts): by hand
        // 0.40 + (2623 - 1650) / (2700 - 1650) x (0.20 - 0.40) = 0.21467
        let z = adc_to_metres(2623.0);
        assert!((z - 0.21467).abs() < 1e-4, "{z}");
        assert!((z - 0.215).abs() < 1e-3);
    }

    #[test]
    fn table_points_clamps_and_inverse() {
        for (c, z) in TABLE {
            assert!((adc_to_metres(c) - z).abs() < 1e-6);
            assert!((metres_to_adc(z) - c).abs() < 1e-3);
        }
        assert_eq!(adc_to_metres(100.0), 1.30);
        assert_eq!(adc_to_metres(4000.0), 0.20);
        for i in 0..=110 {
            let z = 0.20 + i as f32 * 0.01;
            assert!((adc_to_metres(metres_to_adc(z)) - z).abs() < 1e-4);
        }
    }

    #[test]
    fn acceptance_window_holds_the_last_value() {
        let mut s = IrHeight::new(0.0);
        assert!((s.push(1150.0) - 0.60).abs() < 1e-6);
        // 2700 counts = 0.20 m: not strictly above 0.2, so held
        assert!((s.push(2700.0) - 0.60).abs() < 1e-6);
        assert!((s.push(f32::NAN) - 0.60).abs() < 1e-6);
    }
}
