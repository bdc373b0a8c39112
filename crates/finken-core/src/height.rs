//! Height control: the firmware's PID-T1 on the IR height (firmware-facts,
//! finken_model_system.c).
//!
//! `u = Kp (1 + 1/(Tn s) + Tv s) / (1 + T1 s) e`, Tustin at 30 Hz, with the error `e` in
//! metres; `thrust = THRUST_DEFAULT + u / 100`, clamped to [0.25, 1.0].
//!
//! The transfer function is split exactly (partial fractions) into an integrator
//! `Kp / (Tn s)` and a lead-lag `Kp (1 - T1/Tn + Tv s) / (1 + T1 s)`; Tustin is linear, so
//! the sum is the Tustin discretisation of the whole PID-T1. The split makes anti-windup
//! simple: the integrator holds while the thrust is saturated in the direction it would push
//! (conditional integration; the firmware's "crude anti-windup" is not described further).

use crate::discrete::{FirstOrder, Integrator};
use crate::num::{clamp_nan, clamp_sym};
use crate::param::{self, ParamError};

/// Lower thrust clamp (firmware-facts).
pub const THRUST_MIN: f32 = 0.25;
/// Upper thrust clamp (firmware-facts).
pub const THRUST_MAX: f32 = 1.0;
/// The firmware's height loop period: 30 Hz.
pub const PERIOD_30HZ: f32 = 1.0 / 30.0;

/// PID-T1 gains and the thrust default of one copter model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct HeightGains {
    /// Proportional gain, thrust percent per metre.
    pub kp: f32,
    /// Integral (reset) time, s.
    pub tn: f32,
    /// Derivative time, s.
    pub tv: f32,
    /// Lag time constant, s.
    pub t1: f32,
    /// Thrust at zero controller output (the hover estimate).
    pub thrust_default: f32,
}

impl HeightGains {
    /// FINken3 (firmware-facts): Kp 4.741, Tn 6 s, Tv 2.186 s, T1 0.0556 s; THRUST_DEFAULT
    /// is given as 0.32-0.35, the middle 0.335 is used.
    pub const FINKEN3: HeightGains = HeightGains {
        kp: 4.741,
        tn: 6.0,
        tv: 2.186,
        t1: 0.0556,
        thrust_default: 0.335,
    };
    /// FINken2 (firmware-facts): Kp 8, Tn 6 s, Tv 1.5 s, T1 0.04 s; THRUST_DEFAULT 0.45-0.52,
    /// the middle 0.485 is used.
    pub const FINKEN2: HeightGains = HeightGains {
        kp: 8.0,
        tn: 6.0,
        tv: 1.5,
        t1: 0.04,
        thrust_default: 0.485,
    };
}

/// The height controller state.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct HeightController {
    gains: HeightGains,
    integral: Integrator,
    lead_lag: FirstOrder,
    last_thrust: f32,
}

impl HeightController {
    /// The largest error the controller acts on, m; larger errors are clamped, which also
    /// bounds every state.
    pub const ERROR_LIMIT: f32 = 5.0;

    /// A controller with `gains` sampled every `period` seconds (the firmware: 1/30 s).
    pub fn new(gains: HeightGains, period: f32) -> Result<Self, ParamError> {
        param::finite("kp", gains.kp)?;
        param::positive("tn", gains.tn)?;
        param::non_negative("tv", gains.tv)?;
        param::non_negative("t1", gains.t1)?;
        let td = param::finite("thrust_default", gains.thrust_default)?;
        if !(THRUST_MIN..=THRUST_MAX).contains(&td) {
            return Err(ParamError {
                field: "thrust_default",
                reason: "must lie within the thrust clamp [0.25, 1.0]",
            });
        }
        let integral = Integrator::new(
            gains.kp / gains.tn,
            period,
            100.0 * (THRUST_MAX - THRUST_MIN),
        )?;
        let lead_lag = FirstOrder::new(
            gains.kp * gains.tv,
            gains.kp * (1.0 - gains.t1 / gains.tn),
            gains.t1,
            period,
        )?;
        Ok(HeightController {
            gains,
            integral,
            lead_lag,
            last_thrust: td,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &HeightGains {
        &self.gains
    }

    /// One step: the set-point and the measured height (metres; a non-finite measurement
    /// counts as no error). Returns the thrust command in [0.25, 1.0].
    pub fn step(&mut self, setpoint: f32, measured: f32) -> f32 {
        let e = clamp_sym(setpoint - measured, Self::ERROR_LIMIT);
        let pd = self.lead_lag.step(e);
        let trial = self.gains.thrust_default + (self.integral.peek(e) + pd) / 100.0;
        let winding_up = (trial > THRUST_MAX && e > 0.0) || (trial < THRUST_MIN && e < 0.0);
        let i = self.integral.step(e, !winding_up);
        let thrust = clamp_nan(
            self.gains.thrust_default + (i + pd) / 100.0,
            THRUST_MIN,
            THRUST_MAX,
            THRUST_MIN,
        );
        self.last_thrust = thrust;
        thrust
    }

    /// The last thrust command.
    pub fn thrust(&self) -> f32 {
        self.last_thrust
    }

    /// The integrator's share of the output, thrust percent.
    pub fn integral(&self) -> f32 {
        self.integral.value()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Continuous step response of Kp (1 + 1/(Tn s) + Tv s) / (1 + T1 s) for a step of
    /// size `e`: Kp e [t / Tn + (1 - T1/Tn) + (Tv - (1 - T1/Tn) T1) / T1 e^(-t / T1)].
    fn analytic(g: &HeightGains, e: f32, t: f32) -> f32 {
        let r = 1.0 - g.t1 / g.tn;
        g.kp * e * (t / g.tn + r + (g.tv - r * g.t1) / g.t1 * libm::expf(-t / g.t1))
    }

    fn run(g: HeightGains, period: f32, t_end: f32, check_from: f32, tol: f32) {
        let mut c = HeightController::new(g, period).unwrap();
        let e = 0.01; // 1 cm: small enough that the thrust never saturates
        let n = (t_end / period) as usize;
        for k in 0..n {
            let thrust = c.step(0.6, 0.6 - e);
            let u = (thrust - g.thrust_default) * 100.0;
            let t = k as f32 * period;
            let exact = analytic(&g, e, t);
            if t >= check_from {
                assert!(
                    (u - exact).abs() <= tol * exact.abs(),
                    "t {t}: {u} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn finken3_step_response_at_30hz_matches_the_continuous_pid_t1() {
        // At 30 Hz (T = 33 ms against T1 = 56 ms) the first samples of the fast mode differ;
        // from t = 0.5 s on the discrete output is within 1 % of the analytic response.
        run(HeightGains::FINKEN3, PERIOD_30HZ, 10.0, 0.5, 0.01);
        run(HeightGains::FINKEN2, PERIOD_30HZ, 10.0, 0.5, 0.01);
    }

    #[test]
    fn fine_step_reference_matches_from_the_start() {
        // With a 0.1 ms step the Tustin discretisation is the continuous system to 0.5 %.
        run(HeightGains::FINKEN3, 1.0e-4, 2.0, 0.005, 0.005);
    }

    #[test]
    fn thrust_is_clamped_and_the_integrator_does_not_wind_up() {
        let mut c = HeightController::new(HeightGains::FINKEN3, PERIOD_30HZ).unwrap();
        for _ in 0..3000 {
            // 100 s on the ground with a 0.6 m set-point: the thrust saturates high
            let t = c.step(5.6, 0.0);
            assert!((THRUST_MIN..=THRUST_MAX).contains(&t));
        }
        assert!(c.thrust() > 0.99, "{}", c.thrust());
        // conditional integration stops the integrator where the thrust meets the clamp:
        // the error is clamped to 5 m, the lead-lag's DC share is
        // Kp (1 - T1/Tn) 5 = 4.741 x 0.990733 x 5 = 23.485 percent, so the integrator
        // stops near 100 (1.0 - 0.335) - 23.485 = 43.0 percent instead of its 75 limit.
        let wound = c.integral();
        assert!((wound - 43.0).abs() < 1.0, "integral {wound}");
        // at the set-point, the output falls back from the clamp within a second
        let mut left_clamp = None;
        for k in 0..300 {
            if c.step(0.6, 0.6) < THRUST_MAX {
                left_clamp = Some(k);
                break;
            }
        }
        assert!(left_clamp.is_some_and(|k| k < 30), "{left_clamp:?}");
        assert!(
            HeightController::new(
                HeightGains {
                    thrust_default: 2.0,
                    ..HeightGains::FINKEN3
                },
                0.1
            )
            .is_err()
        );
    }
}
