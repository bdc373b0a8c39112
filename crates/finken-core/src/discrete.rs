//! Tustin-discretised linear blocks shared by the controllers.
//!
//! The firmware discretises its controllers with the bilinear (Tustin) transform
//! `s = (2 / T) (z - 1) / (z + 1)` (firmware-facts). Tustin keeps the DC gain and maps the
//! continuous frequency response onto the discrete one with frequency warping.

use crate::num::clamp_sym;
use crate::param::{self, ParamError};

/// First-order block `(n1 s + n0) / (d1 s + 1)`, Tustin-discretised at period `T`.
///
/// With `n1 = Kp Tv`, `n0 = Kp`, `d1 = T1` it is the lead-lag `Kp (1 + Tv s) / (1 + T1 s)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct FirstOrder {
    /// Coefficient of u_k.
    b0: f32,
    /// Coefficient of u_{k-1}.
    b1: f32,
    /// Coefficient of y_{k-1} (already negated).
    a1: f32,
    u_prev: f32,
    y_prev: f32,
    /// Bound on |y| that keeps the state finite whatever the input.
    y_bound: f32,
}

impl FirstOrder {
    /// The block `(n1 s + n0) / (d1 s + 1)` sampled every `period` seconds.
    pub fn new(n1: f32, n0: f32, d1: f32, period: f32) -> Result<Self, ParamError> {
        let period = param::positive("period", period)?;
        let n1 = param::finite("n1", n1)?;
        let n0 = param::finite("n0", n0)?;
        let d1 = param::non_negative("d1", d1)?;
        let k = 2.0 / period;
        let den = d1 * k + 1.0;
        Ok(FirstOrder {
            b0: (n1 * k + n0) / den,
            b1: (n0 - n1 * k) / den,
            a1: -(1.0 - d1 * k) / den,
            u_prev: 0.0,
            y_prev: 0.0,
            y_bound: 1.0e6,
        })
    }

    /// The lead-lag `kp (1 + tv s) / (1 + t1 s)` at `period`.
    pub fn lead_lag(kp: f32, tv: f32, t1: f32, period: f32) -> Result<Self, ParamError> {
        param::finite("kp", kp)?;
        param::non_negative("tv", tv)?;
        param::non_negative("t1", t1)?;
        Self::new(kp * tv, kp, t1, period)
    }

    /// Feeds one sample (non-finite input counts as 0) and returns the output.
    pub fn step(&mut self, u: f32) -> f32 {
        let u = clamp_sym(u, 1.0e6);
        let y = clamp_sym(
            self.b0 * u + self.b1 * self.u_prev + self.a1 * self.y_prev,
            self.y_bound,
        );
        self.u_prev = u;
        self.y_prev = y;
        y
    }

    /// Sets the state as if the input had been `u` for ever (no jump on start-up).
    pub fn settle(&mut self, u: f32) {
        let u = clamp_sym(u, 1.0e6);
        // DC gain: (b0 + b1) / (1 - a1)
        let y = (self.b0 + self.b1) * u / (1.0 - self.a1);
        self.u_prev = u;
        self.y_prev = clamp_sym(y, self.y_bound);
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        self.u_prev = 0.0;
        self.y_prev = 0.0;
    }
}

/// The integrator `ki / s`, Tustin-discretised (the trapezoidal rule) at `period`, with
/// its state bounded to `[-limit, limit]`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Integrator {
    gain_half_t: f32,
    u_prev: f32,
    y: f32,
    limit: f32,
}

impl Integrator {
    /// `ki / s` at `period` seconds, output bounded by `limit`.
    pub fn new(ki: f32, period: f32, limit: f32) -> Result<Self, ParamError> {
        let ki = param::finite("ki", ki)?;
        let period = param::positive("period", period)?;
        let limit = param::non_negative("limit", limit)?;
        Ok(Integrator {
            gain_half_t: ki * period / 2.0,
            u_prev: 0.0,
            y: 0.0,
            limit,
        })
    }

    /// The output after integrating `u`, without committing it.
    pub fn peek(&self, u: f32) -> f32 {
        let u = clamp_sym(u, 1.0e6);
        clamp_sym(self.y + self.gain_half_t * (u + self.u_prev), self.limit)
    }

    /// Integrates `u` if `integrate` is true; otherwise holds the state (conditional
    /// integration, the anti-windup of the height loop). Returns the output.
    pub fn step(&mut self, u: f32, integrate: bool) -> f32 {
        let u = clamp_sym(u, 1.0e6);
        if integrate {
            self.y = self.peek(u);
        }
        self.u_prev = u;
        self.y
    }

    /// The current output.
    pub fn value(&self) -> f32 {
        self.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fine_step_lead_lag_matches_the_analytic_step_response() {
        // Kp (1 + Tv s) / (1 + T1 s) for a unit step: Kp (1 + (Tv - T1) / T1 e^(-t / T1)).
        let (kp, tv, t1) = (3.65f32, 2.29f32, 0.213f32);
        let dt = 1.0e-4;
        let mut b = FirstOrder::lead_lag(kp, tv, t1, dt).unwrap();
        let mut worst = 0.0f32;
        for k in 0..20_000 {
            let y = b.step(1.0);
            // Tustin samples the response at the midpoint of the first interval.
            let t = k as f32 * dt;
            let exact = kp * (1.0 + (tv - t1) / t1 * libm::expf(-t / t1));
            if t > 0.01 {
                worst = worst.max((y - exact).abs() / exact);
            }
        }
        assert!(worst < 2e-3, "relative error {worst}");
    }

    #[test]
    fn integrator_is_the_trapezoidal_rule() {
        let mut i = Integrator::new(2.0, 0.5, 100.0).unwrap();
        // ramp input u = k: integral of 2 u dt with the trapezoid, by hand
        assert_eq!(i.step(0.0, true), 0.0);
        assert_eq!(i.step(1.0, true), 0.5); // 2 * 0.25 * (1 + 0)
        assert_eq!(i.step(2.0, true), 2.0); // + 2 * 0.25 * 3
        assert_eq!(i.step(2.0, false), 2.0); // held
        assert_eq!(i.step(2.0, true), 4.0); // + 2 * 0.25 * 4
        let mut l = Integrator::new(1.0, 1.0, 3.0).unwrap();
        for _ in 0..10 {
            l.step(1.0, true);
        }
        assert_eq!(l.value(), 3.0);
    }

    #[test]
    fn settle_gives_the_dc_gain() {
        let mut b = FirstOrder::lead_lag(3.65, 2.29, 0.213, 0.2).unwrap();
        b.settle(0.5);
        assert!((b.step(0.5) - 3.65 * 0.5).abs() < 1e-5);
    }
}
