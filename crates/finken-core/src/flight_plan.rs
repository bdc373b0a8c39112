//! The flight plan of the FINken copters (firmware-facts, conf/flight_plans/ovgu/free_flight.xml):
//! 15 s idle, take-off at throttle 0.34287 until z > 0.5 m, then the height loop with
//! set-point 0.6 m; on low battery, landing at throttle 0.305 until z < 0.25 m.

use crate::num::{clamp_nan, finite_or};
use crate::param::{self, ParamError};

/// Flight plan parameters; the defaults are the firmware's.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct FlightPlanParams {
    /// Time on the ground before take-off, s (15).
    pub idle_s: f32,
    /// Open-loop take-off throttle (0.34287).
    pub takeoff_throttle: f32,
    /// Height at which take-off hands over to the height loop, m (0.5).
    pub takeoff_done_z: f32,
    /// Hover set-point, m (0.6).
    pub hover_setpoint: f32,
    /// Open-loop landing throttle (0.305).
    pub land_throttle: f32,
    /// Height below which the copter counts as landed, m (0.25).
    pub landed_z: f32,
    /// Battery voltage that triggers landing, V. \[A\] 10.5 V: the lower end of the
    /// firmware's battery compensation; the flight plan's own threshold is not in the facts.
    pub low_battery_v: f32,
}

impl Default for FlightPlanParams {
    fn default() -> Self {
        FlightPlanParams {
            idle_s: 15.0,
            takeoff_throttle: 0.34287,
            takeoff_done_z: 0.5,
            hover_setpoint: 0.6,
            land_throttle: 0.305,
            landed_z: 0.25,
            low_battery_v: 10.5,
        }
    }
}

/// The phase of the flight plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum FlightPhase {
    /// On the ground, motors off, waiting.
    Idle = 0,
    /// Climbing at a fixed throttle.
    TakeOff = 1,
    /// Height loop at the set-point.
    Hover = 2,
    /// Descending at a fixed throttle.
    Land = 3,
    /// Down, motors off.
    Landed = 4,
}

/// What the flight plan asks of the thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, u8)]
pub enum ThrustCommand {
    /// Motors off.
    Off,
    /// A fixed throttle.
    Throttle(f32),
    /// Run the height loop to this set-point (metres).
    Height(f32),
}

/// The flight plan state machine.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct FlightPlan {
    params: FlightPlanParams,
    phase: FlightPhase,
    time_in_phase: f32,
}

impl FlightPlan {
    /// A plan that starts idle.
    pub fn new(params: FlightPlanParams) -> Result<Self, ParamError> {
        param::non_negative("idle_s", params.idle_s)?;
        param::positive("takeoff_throttle", params.takeoff_throttle)?;
        param::positive("takeoff_done_z", params.takeoff_done_z)?;
        param::positive("hover_setpoint", params.hover_setpoint)?;
        param::positive("land_throttle", params.land_throttle)?;
        param::non_negative("landed_z", params.landed_z)?;
        param::non_negative("low_battery_v", params.low_battery_v)?;
        Ok(FlightPlan {
            params,
            phase: FlightPhase::Idle,
            time_in_phase: 0.0,
        })
    }

    /// A plan that starts already hovering (for scenarios that begin in the air).
    pub fn hovering(params: FlightPlanParams) -> Result<Self, ParamError> {
        let mut p = Self::new(params)?;
        p.phase = FlightPhase::Hover;
        Ok(p)
    }

    /// The current phase.
    pub fn phase(&self) -> FlightPhase {
        self.phase
    }

    /// Advances by `dt` seconds with the measured height `z` (m) and battery voltage `volts`;
    /// returns the thrust command. Non-finite inputs are ignored (treated as "no change").
    pub fn step(&mut self, dt: f32, z: f32, volts: f32) -> ThrustCommand {
        let p = self.params;
        self.time_in_phase += clamp_nan(dt, 0.0, 1.0e3, 0.0);
        let low_battery = finite_or(volts, f32::INFINITY) < p.low_battery_v;
        let next = match self.phase {
            FlightPhase::Idle if self.time_in_phase >= p.idle_s && !low_battery => {
                FlightPhase::TakeOff
            }
            FlightPhase::TakeOff | FlightPhase::Hover if low_battery => FlightPhase::Land,
            FlightPhase::TakeOff if z.is_finite() && z > p.takeoff_done_z => FlightPhase::Hover,
            FlightPhase::Land if z.is_finite() && z < p.landed_z => FlightPhase::Landed,
            same => same,
        };
        if next != self.phase {
            self.phase = next;
            self.time_in_phase = 0.0;
        }
        match self.phase {
            FlightPhase::Idle | FlightPhase::Landed => ThrustCommand::Off,
            FlightPhase::TakeOff => ThrustCommand::Throttle(p.takeoff_throttle),
            FlightPhase::Hover => ThrustCommand::Height(p.hover_setpoint),
            FlightPhase::Land => ThrustCommand::Throttle(p.land_throttle),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plan_in_order() {
        let mut f = FlightPlan::new(FlightPlanParams::default()).unwrap();
        let dt = 1.0 / 30.0;
        for _ in 0..449 {
            assert_eq!(f.step(dt, 0.0, 12.0), ThrustCommand::Off);
        }
        // 15 s reached: take-off
        let mut k = 0;
        while f.step(dt, 0.0, 12.0) == ThrustCommand::Off {
            k += 1;
            assert!(k < 3);
        }
        assert_eq!(f.phase(), FlightPhase::TakeOff);
        assert_eq!(f.step(dt, 0.45, 12.0), ThrustCommand::Throttle(0.34287));
        assert_eq!(f.step(dt, 0.51, 12.0), ThrustCommand::Height(0.6));
        assert_eq!(f.step(dt, f32::NAN, f32::NAN), ThrustCommand::Height(0.6));
        assert_eq!(f.step(dt, 0.6, 10.4), ThrustCommand::Throttle(0.305));
        assert_eq!(f.step(dt, 0.3, 10.4), ThrustCommand::Throttle(0.305));
        assert_eq!(f.step(dt, 0.24, 10.4), ThrustCommand::Off);
        assert_eq!(f.phase(), FlightPhase::Landed);
    }
}
