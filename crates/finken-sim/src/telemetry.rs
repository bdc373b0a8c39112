//! The telemetry link as the ground station sees it: each copter's Paparazzi downlink sends
//! FINKEN_SENSOR_MODEL every 0.1 s (and any other periodic messages the scenario lists)
//! through its UART at 38400 baud into an 802.15.4 modem in transparent mode; the ground
//! modem hands every copter's bytes to the ground station through one UART at the same rate
//! (firmware-facts, Telemetry).
//!
//! The byte budget is enforced where Paparazzi enforces it: a message that does not fit in the
//! free space of the copter's transmit buffer is dropped whole (Paparazzi's downlink checks
//! the free space first and counts an overrun); one that fits waits for the bytes ahead of
//! it. The ground side queues the copters' messages in arrival order and drops a message
//! that does not fit in its buffer. Delivery is the moment its last byte reaches the ground
//! station. The radio hop itself (250 kbit/s) is taken as instantaneous \[A\].
//!
//! Sizes (Paparazzi's PPRZ transport): STX, length, checksum A and B, plus the message
//! header's sender and message ids: 6 bytes around the payload; 10 bits per byte on the
//! wire (8N1).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Bytes the PPRZ transport adds to a payload: STX, length, sender id, message id, ck_a, ck_b.
pub const PPRZ_OVERHEAD: u32 = 6;
/// Bits on the wire per byte: 8 data bits, a start bit and a stop bit (8N1).
pub const BITS_PER_BYTE: u32 = 10;

/// A downlink message the link can carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum Message {
    /// id 217: front, right, left, back sonars (uint16 cm), diff_x, diff_y (int16 cm \[A\]
    /// for the type), then 15 floats: position x/y/z, pitch/roll/yaw, velocities, rates,
    /// accelerations (firmware-facts).
    FinkenSensorModel,
    /// id 216: front, right, back, left as uint16 cm.
    SonarArray,
    /// id 252: the IR distance (float) and raw counts (uint16 \[A\]).
    FinkenIrAdc,
    /// Paparazzi's ATTITUDE: phi, psi, theta as floats.
    Attitude,
}

impl Message {
    /// Payload bytes.
    pub fn payload_bytes(self) -> u32 {
        match self {
            Message::FinkenSensorModel => 4 * 2 + 2 * 2 + 15 * 4,
            Message::SonarArray => 4 * 2,
            Message::FinkenIrAdc => 4 + 2,
            Message::Attitude => 3 * 4,
        }
    }

    /// Bytes on the link, framing included.
    pub fn frame_bytes(self) -> u32 {
        self.payload_bytes() + PPRZ_OVERHEAD
    }

    /// Its Paparazzi name.
    pub fn name(self) -> &'static str {
        match self {
            Message::FinkenSensorModel => "FINKEN_SENSOR_MODEL",
            Message::SonarArray => "SONAR_ARRAY",
            Message::FinkenIrAdc => "FINKEN_IR_ADC",
            Message::Attitude => "ATTITUDE",
        }
    }
}

/// One periodic message of the telemetry configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Periodic {
    /// Which message.
    pub message: Message,
    /// Its period on the copter's clock, s.
    pub period_s: f64,
}

/// The `[telemetry]` table of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TelemetryParams {
    /// Model the link (the log's `/telemetry/...` topic and the summary's counts).
    pub enabled: bool,
    /// UART rate of the copters' and the ground station's modems (firmware-facts: 38400).
    pub baud: u32,
    /// The copter's UART transmit buffer, bytes. \[A\] 128: a common Paparazzi
    /// UART_TX_BUFFER_SIZE; the facts do not give the FINken's.
    pub tx_buffer_bytes: u32,
    /// The ground modem's buffer towards the ground station, bytes. \[A\] 128, as above.
    pub ground_buffer_bytes: u32,
    /// The periodic messages (firmware-facts: FINKEN_SENSOR_MODEL every 0.1 s).
    pub messages: Vec<Periodic>,
}

impl Default for TelemetryParams {
    fn default() -> Self {
        TelemetryParams {
            enabled: true,
            baud: 38_400,
            tx_buffer_bytes: 128,
            ground_buffer_bytes: 128,
            messages: vec![Periodic {
                message: Message::FinkenSensorModel,
                period_s: 0.1,
            }],
        }
    }
}

impl TelemetryParams {
    /// Bytes per second the UART carries.
    pub fn bytes_per_s(&self) -> f64 {
        f64::from(self.baud) / f64::from(BITS_PER_BYTE)
    }

    /// Why the parameters are unusable, naming the field, or None.
    pub fn check(&self) -> Option<(String, &'static str)> {
        if !(1_200..=1_000_000).contains(&self.baud) {
            return Some(("baud".into(), "must lie between 1200 and 1 000 000"));
        }
        let largest = self
            .messages
            .iter()
            .map(|m| m.message.frame_bytes())
            .max()
            .unwrap_or(0);
        for (name, v) in [
            ("tx_buffer_bytes", self.tx_buffer_bytes),
            ("ground_buffer_bytes", self.ground_buffer_bytes),
        ] {
            if v < largest || v > 1 << 20 {
                return Some((
                    name.into(),
                    "must hold the largest message (FINKEN_SENSOR_MODEL: 78 bytes) and be at most 1 MiB",
                ));
            }
        }
        for (i, m) in self.messages.iter().enumerate() {
            if !(m.period_s.is_finite() && m.period_s >= 0.001 && m.period_s <= 3600.0) {
                return Some((
                    format!("messages[{i}].period_s"),
                    "must lie between 0.001 and 3600 s",
                ));
            }
        }
        None
    }
}

/// What FINKEN_SENSOR_MODEL carries, as the copter filled it in when it queued the message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorModel {
    /// Sonars front, right, left, back (the message's order), cm.
    pub sonars_cm: [u16; 4],
    /// Wall-Avoid's inputs, cm: back minus front and right minus left of the filtered
    /// sonars, each capped at 1.2 m (the firmware's distance_diff_x, distance_diff_y).
    pub diff_cm: [i16; 2],
    /// Position x, y, z, m: x and y are 0 (no positioning on board), z is the IR height.
    pub position: [f32; 3],
    /// Pitch, roll, yaw, rad (the message's order).
    pub attitude: [f32; 3],
    /// Velocities, m/s: 0 (nothing on board estimates them).
    pub velocity: [f32; 3],
    /// Body rates p, q, r, rad/s.
    pub rates: [f32; 3],
    /// Specific force, FRD, m/s^2.
    pub accel: [f32; 3],
}

/// A message that reached the ground station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// Copter index.
    pub copter: u32,
    /// Which message.
    pub message: Message,
    /// World time it was queued on the copter, s.
    pub sent_s: f64,
    /// World time its last byte reached the ground station, s.
    pub received_s: f64,
    /// Its content (FINKEN_SENSOR_MODEL only).
    pub content: Option<SensorModel>,
}

/// Per-copter counts of the link, for the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LinkCounts {
    /// Messages the copter tried to send.
    pub queued: u64,
    /// Dropped on board: the transmit buffer was full (Paparazzi's overrun count).
    pub dropped_onboard: u64,
    /// Dropped at the ground modem: its buffer was full.
    pub dropped_ground: u64,
    /// Lost while the link was down (a fault).
    pub lost_link_down: u64,
    /// Reached the ground station.
    pub delivered: u64,
    /// Sum of the delivery delays, s (mean = sum / delivered).
    pub delay_sum_s: f64,
    /// Longest delivery delay, s.
    pub delay_max_s: f64,
}

#[derive(Debug, Clone, Copy)]
struct InFlight {
    message: Message,
    sent_s: f64,
    content: Option<SensorModel>,
}

/// The link of every copter and the ground station.
#[derive(Debug, Clone)]
pub struct Link {
    params: TelemetryParams,
    rate: f64,
    /// Per copter: when its UART has sent everything queued, world s.
    uart_free_s: Vec<f64>,
    /// Per copter and periodic message: the next message's number.
    next_k: Vec<Vec<u64>>,
    /// Messages on their way to the ground modem, by (arrival ns, copter, sequence).
    in_flight: BTreeMap<(u64, u32, u64), InFlight>,
    ground_free_s: f64,
    sequence: u64,
    /// Per copter counts.
    pub counts: Vec<LinkCounts>,
    /// Delivered since the log last took them, in delivery order.
    pub received: Vec<Received>,
}

impl Link {
    /// A link for `copters` copters.
    pub fn new(params: &TelemetryParams, copters: usize) -> Self {
        Link {
            rate: params.bytes_per_s(),
            uart_free_s: vec![0.0; copters],
            next_k: vec![vec![0; params.messages.len()]; copters],
            in_flight: BTreeMap::new(),
            ground_free_s: 0.0,
            sequence: 0,
            counts: vec![LinkCounts::default(); copters],
            received: Vec::new(),
            params: params.clone(),
        }
    }

    /// The messages copter `i` has due by world time `now_s`, given its clock (`local_s`
    /// maps world time to the copter's clock, `world_s` the other way): (message, world
    /// time it is queued).
    pub fn due(
        &mut self,
        i: usize,
        local_now_s: f64,
        world_s: impl Fn(f64) -> f64,
    ) -> Vec<(Message, f64)> {
        let mut out = Vec::new();
        for (m, p) in self.params.messages.iter().enumerate() {
            let k = &mut self.next_k[i][m];
            while (*k as f64) * p.period_s <= local_now_s {
                out.push((p.message, world_s(*k as f64 * p.period_s)));
                *k += 1;
            }
        }
        out
    }

    /// Copter `i` queues a message at world time `t_s`; with `link_up` false it is lost.
    pub fn send(
        &mut self,
        i: usize,
        message: Message,
        t_s: f64,
        content: Option<SensorModel>,
        link_up: bool,
    ) {
        let c = &mut self.counts[i];
        c.queued += 1;
        if !link_up {
            c.lost_link_down += 1;
            return;
        }
        let bytes = f64::from(message.frame_bytes());
        let backlog = (self.uart_free_s[i] - t_s).max(0.0) * self.rate;
        if backlog + bytes > f64::from(self.params.tx_buffer_bytes) + 1e-9 {
            c.dropped_onboard += 1;
            return;
        }
        let done = self.uart_free_s[i].max(t_s) + bytes / self.rate;
        self.uart_free_s[i] = done;
        let ns = (done * 1e9).round() as u64;
        self.sequence += 1;
        self.in_flight.insert(
            (ns, i as u32, self.sequence),
            InFlight {
                message,
                sent_s: t_s,
                content,
            },
        );
    }

    /// Passes every message that has reached the ground modem by `now_s` through the ground
    /// station's UART, in arrival order.
    pub fn advance(&mut self, now_s: f64) {
        let limit = (now_s * 1e9).round() as u64;
        while let Some(entry) = self.in_flight.first_entry() {
            let (ns, copter, _) = *entry.key();
            if ns > limit {
                break;
            }
            let m = entry.remove();
            let arrive = ns as f64 * 1e-9;
            let bytes = f64::from(m.message.frame_bytes());
            let backlog = (self.ground_free_s - arrive).max(0.0) * self.rate;
            let c = &mut self.counts[copter as usize];
            if backlog + bytes > f64::from(self.params.ground_buffer_bytes) + 1e-9 {
                c.dropped_ground += 1;
                continue;
            }
            let done = self.ground_free_s.max(arrive) + bytes / self.rate;
            self.ground_free_s = done;
            let delay = done - m.sent_s;
            c.delivered += 1;
            c.delay_sum_s += delay;
            c.delay_max_s = c.delay_max_s.max(delay);
            self.received.push(Received {
                copter,
                message: m.message,
                sent_s: m.sent_s,
                received_s: done,
                content: m.content,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor_model_only(period_s: f64) -> TelemetryParams {
        TelemetryParams {
            messages: vec![Periodic {
                message: Message::FinkenSensorModel,
                period_s,
            }],
            ..TelemetryParams::default()
        }
    }

    #[test]
    fn frame_sizes_follow_the_pprz_transport() {
        // 4 uint16 + 2 int16 + 15 float = 72, plus 6 bytes of framing
        assert_eq!(Message::FinkenSensorModel.frame_bytes(), 78);
        assert_eq!(Message::SonarArray.frame_bytes(), 14);
        assert_eq!(Message::Attitude.frame_bytes(), 18);
    }

    #[test]
    fn one_copter_at_10_hz_is_delivered_after_its_bytes_took_their_time() {
        let p = sensor_model_only(0.1);
        let mut l = Link::new(&p, 1);
        l.send(0, Message::FinkenSensorModel, 1.0, None, true);
        l.advance(2.0);
        // 78 bytes at 3840 B/s on the copter's UART, then again on the ground's
        let expect = 2.0 * 78.0 / 3840.0;
        let r = l.received[0];
        assert!((r.received_s - r.sent_s - expect).abs() < 1e-9);
    }

    #[test]
    fn a_full_transmit_buffer_drops_whole_messages() {
        // 128 bytes hold one 78-byte message; a second queued at once does not fit
        let p = sensor_model_only(0.1);
        let mut l = Link::new(&p, 1);
        l.send(0, Message::FinkenSensorModel, 0.0, None, true);
        l.send(0, Message::FinkenSensorModel, 0.0, None, true);
        // after 50 bytes have left (13 ms) the backlog is 28 bytes: 28 + 78 fits
        l.send(0, Message::FinkenSensorModel, 50.0 / 3840.0, None, true);
        l.advance(1.0);
        assert_eq!(l.counts[0].dropped_onboard, 1);
        assert_eq!(l.counts[0].delivered, 2);
    }

    #[test]
    fn six_copters_at_10_hz_overload_the_ground_uart() {
        // 6 x 780 B/s = 4680 B/s > 3840 B/s: the ground UART runs (nearly) full and drops
        // the rest; evenly staggered copters leave it little idle time
        let p = sensor_model_only(0.1);
        let mut l = Link::new(&p, 6);
        for k in 0..1000 {
            for i in 0..6 {
                l.send(
                    i,
                    Message::FinkenSensorModel,
                    k as f64 * 0.1 + i as f64 / 60.0,
                    None,
                    true,
                );
            }
            l.advance(k as f64 * 0.1);
        }
        l.advance(1000.0);
        let delivered: u64 = l.counts.iter().map(|c| c.delivered).sum();
        let dropped: u64 = l.counts.iter().map(|c| c.dropped_ground).sum();
        assert_eq!(delivered + dropped, 6000);
        let rate = delivered as f64 * 78.0 / 100.0;
        assert!(rate <= 3840.0 + 1.0, "{rate}");
        assert!(rate > 3840.0 * 0.8, "the link should run near full: {rate}");
        assert!(dropped > 0);
    }

    #[test]
    fn a_bad_configuration_names_its_field() {
        let p = TelemetryParams {
            tx_buffer_bytes: 10,
            ..TelemetryParams::default()
        };
        assert_eq!(p.check().map(|e| e.0), Some("tx_buffer_bytes".into()));
        let mut p = sensor_model_only(f64::NAN);
        assert_eq!(p.check().map(|e| e.0), Some("messages[0].period_s".into()));
        p.messages.clear();
        assert_eq!(p.check(), None);
    }
}
