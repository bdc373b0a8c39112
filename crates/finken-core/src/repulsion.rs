//! Potential-field behaviours that turn sonar readings into roll/pitch set-points: the
//! paper's repulsion (eq. 1-3) and the V-REP script's variant (firmware-facts).
//!
//! Both produce a desired displacement in the body frame (x forward, y right), which a PD
//! controller maps to attitude, clamped, as the V-REP model did (P = 2, D = 4, +-10 degrees,
//! firmware-facts). \[A\] The PD works in degrees per metre (the Lua script's units are not
//! stated; degrees per metre gives the same order of gain as the firmware's 3.65), and its D
//! term acts on the change of the displacement from one step to the next, as V-REP's Lua
//! controllers difference successive steps without dividing by the step.

use crate::Attitude;
use crate::num::{clamp_nan, clamp_sym, finite_or};
use crate::param::{self, ParamError};
use crate::rng::{NO_SONAR, Purpose, Stream};
use crate::sonar::{Sonar, SonarArray};

/// Parameters of the PD that maps a displacement to attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PdParams {
    /// Proportional gain, degrees per metre (V-REP: 2).
    pub kp: f32,
    /// Derivative gain, degrees per metre of change from one step to the next (V-REP: 4).
    pub kd: f32,
    /// Output clamp, degrees (V-REP: 10).
    pub limit_deg: f32,
}

impl Default for PdParams {
    fn default() -> Self {
        PdParams {
            kp: 2.0,
            kd: 4.0,
            limit_deg: 10.0,
        }
    }
}

/// PD from a body-frame displacement `(x forward, y right)` to attitude: a displacement
/// forwards needs nose down (negative pitch), to the right needs positive roll.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct DisplacementPd {
    params: PdParams,
    prev: [f32; 2],
    primed: bool,
}

impl DisplacementPd {
    /// A PD with these parameters.
    pub fn new(params: PdParams) -> Result<Self, ParamError> {
        param::finite("kp", params.kp)?;
        param::finite("kd", params.kd)?;
        param::positive("limit_deg", params.limit_deg)?;
        Ok(DisplacementPd {
            params,
            prev: [0.0; 2],
            primed: false,
        })
    }

    /// One step with the desired displacement `d` (metres, body frame).
    pub fn step(&mut self, d: [f32; 2]) -> Attitude {
        let d = [clamp_sym(d[0], 100.0), clamp_sym(d[1], 100.0)];
        if !self.primed {
            self.prev = d;
            self.primed = true;
        }
        let p = &self.params;
        let out = |i: usize| {
            let change = d[i] - self.prev[i];
            clamp_sym(p.kp * d[i] + p.kd * change, p.limit_deg)
        };
        let (fx, fy) = (out(0), out(1));
        self.prev = d;
        Attitude::from_deg(fy, -fx)
    }
}

/// Parameters of the paper's repulsion, eq. 1-3 (paper section 3.3).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PaperParams {
    /// Attraction `a` (paper: 0).
    pub a: f32,
    /// Repulsion strength `b` (paper: 4).
    pub b: f32,
    /// Repulsion range `c`, m (paper: 1.5).
    pub c: f32,
    /// The sonar maximum, m: a reading at or above it detects nothing (paper: 3 m).
    pub max_range: f32,
    /// The PD that maps the displacement to attitude.
    pub pd: PdParams,
}

impl Default for PaperParams {
    fn default() -> Self {
        PaperParams {
            a: 0.0,
            b: 4.0,
            c: 1.5,
            max_range: 3.0,
            pd: PdParams::default(),
        }
    }
}

/// Eq. 1-2 of the paper for one axis pair: the displacement `-(a - b e^(-|D|/c)) D` with
/// `D = d_near - d_far` if either sonar of the pair detects something, else 0.
pub fn paper_axis(a: f32, b: f32, c: f32, max_range: f32, d_pos: f32, d_neg: f32) -> f32 {
    let max = finite_or(max_range, 3.0);
    let d_pos = clamp_nan(d_pos, 0.0, max, max);
    let d_neg = clamp_nan(d_neg, 0.0, max, max);
    if d_pos >= max && d_neg >= max {
        return 0.0;
    }
    let d = d_pos - d_neg;
    let c = if c.is_finite() && c > 0.0 { c } else { 1.5 };
    let f = -(finite_or(a, 0.0) - finite_or(b, 0.0) * libm::expf(-libm::fabsf(d) / c)) * d;
    clamp_sym(f, 1.0e3)
}

/// The paper's displacement (eq. 1-2) in the body frame from four readings (metres):
/// x from front and back, y from right and left.
pub fn paper_displacement(p: &PaperParams, r: &SonarArray<f32>) -> [f32; 2] {
    [
        paper_axis(p.a, p.b, p.c, p.max_range, r[Sonar::Front], r[Sonar::Back]),
        paper_axis(p.a, p.b, p.c, p.max_range, r[Sonar::Right], r[Sonar::Left]),
    ]
}

/// The paper's behaviour: eq. 1-2 followed by the PD.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct PaperRepulsion {
    params: PaperParams,
    pd: DisplacementPd,
}

impl PaperRepulsion {
    /// The behaviour with these parameters.
    pub fn new(params: PaperParams) -> Result<Self, ParamError> {
        param::finite("a", params.a)?;
        param::finite("b", params.b)?;
        param::positive("c", params.c)?;
        param::positive("max_range", params.max_range)?;
        Ok(PaperRepulsion {
            params,
            pd: DisplacementPd::new(params.pd)?,
        })
    }

    /// One step with the filtered readings; returns the attitude set-point.
    pub fn step(&mut self, readings: &SonarArray<f32>) -> Attitude {
        self.pd.step(paper_displacement(&self.params, readings))
    }
}

/// Parameters of the V-REP swarm script's behaviour (firmware-facts, paperSwarm branch).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct VrepParams {
    /// Attraction `a` (script: 1).
    pub a: f32,
    /// Repulsion strength `b` (script: 4).
    pub b: f32,
    /// Range `c` of the squared exponent, m^2 (script: 1.5).
    pub c: f32,
    /// Weight of the potential term (script: 0.8).
    pub potential_weight: f32,
    /// Weight of the exploration term, times `a` (script: 0.2).
    pub exploration_weight: f32,
    /// Steps between exploration targets (script: 20).
    pub refresh_steps: u32,
    /// Exploration scale with an obstacle seen (script: 3) and without (script: 6).
    pub scale_seen: f32,
    /// Exploration scale with nothing seen.
    pub scale_free: f32,
    /// A reading at or above this detects nothing, m (V-REP sonar: 7.5).
    pub max_range: f32,
    /// The PD that maps the command to attitude.
    pub pd: PdParams,
}

impl Default for VrepParams {
    fn default() -> Self {
        VrepParams {
            a: 1.0,
            b: 4.0,
            c: 1.5,
            potential_weight: 0.8,
            exploration_weight: 0.2,
            refresh_steps: 20,
            scale_seen: 3.0,
            scale_free: 6.0,
            max_range: 7.5,
            pd: PdParams::default(),
        }
    }
}

/// The V-REP behaviour: every detecting sonar gives an axis vector `D` towards its hit;
/// the command is `w_p sum D (a - b e^(-|D|^2 / c)) + w_e a target`, with a random target
/// refreshed every 20 steps from the copter's own stream.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct VrepRepulsion {
    params: VrepParams,
    pd: DisplacementPd,
    stream: Stream,
    steps: u64,
}

impl VrepRepulsion {
    /// The behaviour for `copter` with `seed`.
    pub fn new(params: VrepParams, seed: u64, copter: u32) -> Result<Self, ParamError> {
        param::finite("a", params.a)?;
        param::finite("b", params.b)?;
        param::positive("c", params.c)?;
        param::finite("potential_weight", params.potential_weight)?;
        param::finite("exploration_weight", params.exploration_weight)?;
        param::finite("scale_seen", params.scale_seen)?;
        param::finite("scale_free", params.scale_free)?;
        param::positive("max_range", params.max_range)?;
        if params.refresh_steps == 0 {
            return Err(ParamError {
                field: "refresh_steps",
                reason: "must be at least 1",
            });
        }
        Ok(VrepRepulsion {
            params,
            pd: DisplacementPd::new(params.pd)?,
            stream: Stream::new(seed, copter, NO_SONAR, Purpose::EXPLORATION),
            steps: 0,
        })
    }

    /// The potential part of the command (no exploration), body frame, metres; and
    /// whether any sonar saw something.
    pub fn potential(&self, r: &SonarArray<f32>) -> ([f32; 2], bool) {
        let p = &self.params;
        let mut sum = [0.0f32; 2];
        let mut seen = false;
        for s in Sonar::ALL {
            let d = clamp_nan(r[s], 0.0, p.max_range, p.max_range);
            if d >= p.max_range {
                continue;
            }
            seen = true;
            let w = p.a - p.b * libm::expf(-d * d / p.c);
            let axis = s.axis();
            sum[0] += axis[0] * d * w;
            sum[1] += axis[1] * d * w;
        }
        (
            [sum[0] * p.potential_weight, sum[1] * p.potential_weight],
            seen,
        )
    }

    /// The unit exploration target in force at step `step`: components in {-1, 0, 1}.
    pub fn exploration_target(&self, step: u64) -> [f32; 2] {
        let k = step / self.params.refresh_steps as u64;
        let c = |i: u64| self.stream.up_to(2 * k + i, 2) as f32 - 1.0;
        [c(0), c(1)]
    }

    /// One step with the readings; returns the attitude set-point.
    pub fn step(&mut self, readings: &SonarArray<f32>) -> Attitude {
        let p = self.params;
        let (pot, seen) = self.potential(readings);
        let target = self.exploration_target(self.steps);
        let scale = if seen { p.scale_seen } else { p.scale_free };
        let w = p.exploration_weight * p.a * scale;
        self.steps += 1;
        self.pd
            .step([pot[0] + w * target[0], pot[1] + w * target[1]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_repulsion_by_hand() {
        // |D| = 1.5 m, b = 4, c = 1.5: 4 x 1.5 x e^-1 = 2.2073
        let f = paper_axis(0.0, 4.0, 1.5, 3.0, 3.0, 1.5);
        assert!((f - 4.0 * 1.5 * (-1.0f32).exp()).abs() < 1e-5);
        assert!((f - 2.2073).abs() < 1e-4);
        // a wall in front (front 0.5, back nothing = 3 m) pushes backwards (-x)
        let r = SonarArray::new(0.5, 3.0, 3.0, 3.0);
        let d = paper_displacement(&PaperParams::default(), &r);
        // D = 0.5 - 3.0 = -2.5: 4 e^(-2.5/1.5) (-2.5) = -1.8888
        assert!((d[0] + 1.8888).abs() < 1e-3 && d[1] == 0.0, "{d:?}");
        // nothing seen: no force
        let none = paper_displacement(&PaperParams::default(), &SonarArray::splat(3.0));
        assert_eq!(none, [0.0, 0.0]);
    }

    #[test]
    fn attitude_signs_follow_the_body_frame() {
        // wall in front -> push back -> nose up (pitch > 0)
        let mut b = PaperRepulsion::new(PaperParams::default()).unwrap();
        let a = b.step(&SonarArray::new(0.5, 3.0, 3.0, 3.0));
        assert!(a.pitch > 0.0 && a.roll == 0.0);
        // wall on the right -> push left -> roll < 0
        let mut b = PaperRepulsion::new(PaperParams::default()).unwrap();
        let a = b.step(&SonarArray::new(3.0, 0.5, 3.0, 3.0));
        assert!(a.roll < 0.0 && a.pitch == 0.0);
        // PD output clamped to 10 degrees
        let mut pd = DisplacementPd::new(PdParams::default()).unwrap();
        let a = pd.step([-50.0, 50.0]);
        assert!((a.pitch.to_degrees() - 10.0).abs() < 1e-4);
        assert!((a.roll.to_degrees() - 10.0).abs() < 1e-4);
    }

    #[test]
    fn vrep_potential_repels_near_and_attracts_far() {
        let b = VrepRepulsion::new(VrepParams::default(), 1, 0).unwrap();
        // front at 0.5 m: weight 1 - 4 e^(-0.25/1.5) = -2.386; D = (0.5, 0) x 0.8
        let (p, seen) = b.potential(&SonarArray::new(0.5, 7.5, 7.5, 7.5));
        assert!(seen);
        let expect = 0.8 * 0.5 * (1.0 - 4.0 * (-0.25f32 / 1.5).exp());
        assert!((p[0] - expect).abs() < 1e-5 && p[0] < 0.0);
        // front at 3 m: weight 1 - 4 e^-6 > 0, so attraction forwards
        let (p, _) = b.potential(&SonarArray::new(3.0, 7.5, 7.5, 7.5));
        assert!(p[0] > 0.0);
    }

    #[test]
    fn vrep_exploration_is_per_copter_and_refreshed_every_20_steps() {
        let b = VrepRepulsion::new(VrepParams::default(), 5, 2).unwrap();
        for s in 0..20 {
            assert_eq!(b.exploration_target(s), b.exploration_target(0));
        }
        let mut changed = false;
        let mut values = [false; 3];
        for s in 0..2000 {
            let t = b.exploration_target(s);
            changed |= t != b.exploration_target(0);
            for c in t {
                assert!(c == -1.0 || c == 0.0 || c == 1.0);
                values[(c + 1.0) as usize] = true;
            }
        }
        assert!(changed && values == [true; 3]);
        let other = VrepRepulsion::new(VrepParams::default(), 5, 3).unwrap();
        let differs =
            (0..100).any(|k| other.exploration_target(k * 20) != b.exploration_target(k * 20));
        assert!(differs);
    }
}
