//! Counter-based randomness.
//!
//! A draw is a pure function of (seed, copter, sonar, purpose, k): the SplitMix64 finaliser
//! applied to a key folded from those fields. There is no generator state to share, so a
//! copter's sequence is the same whether it flies alone or among ten thousand others, in
//! whatever order they are evaluated and on whatever thread (model section 3).

/// What a random number is for. Streams of different purposes never share draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct Purpose(pub u16);

impl Purpose {
    /// Per-ping firing jitter.
    pub const PING_JITTER: Purpose = Purpose(1);
    /// The two alternating delays of an EERUF schedule.
    pub const EERUF_DELAYS: Purpose = Purpose(2);
    /// A copter's boot phase (when its firmware starts relative to the others).
    pub const BOOT_PHASE: Purpose = Purpose(3);
    /// The V-REP behaviour's random exploration target.
    pub const EXPLORATION: Purpose = Purpose(4);
    /// Sonar range noise.
    pub const SONAR_NOISE: Purpose = Purpose(5);
    /// A copter's clock error.
    pub const CLOCK_ERROR: Purpose = Purpose(6);
    /// IR sensor noise.
    pub const IR_NOISE: Purpose = Purpose(7);
    /// IMU noise.
    pub const IMU_NOISE: Purpose = Purpose(8);
    /// Scripted pilot input.
    pub const PILOT: Purpose = Purpose(9);
    /// Randomly timed fault injection.
    pub const FAULT: Purpose = Purpose(10);
    /// The first purpose number free for users' own streams.
    pub const USER: Purpose = Purpose(0x8000);
}

/// A sonar field value for streams that belong to the whole copter, not to one sonar.
pub const NO_SONAR: u8 = 0xff;

/// The SplitMix64 finaliser: a bijective 64-bit mixer (Steele, Lea, Flood 2014).
#[inline]
pub const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The identity of one random stream: everything but the counter `k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C)]
pub struct Stream {
    key: u64,
}

impl Stream {
    /// The stream for (seed, copter, sonar, purpose). Use [`NO_SONAR`] for copter-wide
    /// streams.
    pub const fn new(seed: u64, copter: u32, sonar: u8, purpose: Purpose) -> Self {
        let mut h = splitmix64(seed);
        h = splitmix64(h ^ copter as u64);
        h = splitmix64(h ^ (((purpose.0 as u64) << 8) | sonar as u64));
        Stream { key: h }
    }

    /// Draw number `k` of this stream: 64 uniformly distributed bits.
    #[inline]
    pub const fn bits(&self, k: u64) -> u64 {
        splitmix64(self.key ^ splitmix64(k))
    }

    /// Draw `k` as a uniform number in `[0, 1)` with 24 bits of resolution.
    #[inline]
    pub fn unit_f32(&self, k: u64) -> f32 {
        (self.bits(k) >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Draw `k` as a uniform number in `[0, 1)` with 53 bits of resolution.
    #[inline]
    pub fn unit_f64(&self, k: u64) -> f64 {
        (self.bits(k) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Draw `k` as a uniform integer in `[0, n]` (inclusive), without modulo bias beyond
    /// 2^-64.
    #[inline]
    pub const fn up_to(&self, k: u64, n: u64) -> u64 {
        ((self.bits(k) as u128 * (n as u128 + 1)) >> 64) as u64
    }

    /// Draw `k` as a standard normal number (Box-Muller on two 24-bit uniforms). Finite:
    /// the magnitude never exceeds about 5.8.
    pub fn normal_f32(&self, k: u64) -> f32 {
        let b = self.bits(k);
        // Two independent 24-bit uniforms from one draw; u1 in (0, 1].
        let u1 = ((b >> 40) as f32 + 1.0) * (1.0 / (1u32 << 24) as f32);
        let u2 = ((b >> 8) & 0xff_ffff) as f32 * (1.0 / (1u32 << 24) as f32);
        libm::sqrtf(-2.0 * libm::logf(u1)) * libm::cosf(core::f32::consts::TAU * u2)
    }

    /// Draw `k` as two independent standard normal numbers (both halves of the Box-Muller
    /// transform of the uniforms [`Stream::normal_f32`] uses: its value, and the sine
    /// partner), for half the cost per number.
    #[inline]
    pub fn normal_pair_f32(&self, k: u64) -> [f32; 2] {
        let b = self.bits(k);
        let u1 = ((b >> 40) as f32 + 1.0) * (1.0 / (1u32 << 24) as f32);
        let u2 = ((b >> 8) & 0xff_ffff) as f32 * (1.0 / (1u32 << 24) as f32);
        let r = libm::sqrtf(-2.0 * libm::logf(u1));
        let (s, c) = libm::sincosf(core::f32::consts::TAU * u2);
        [r * c, r * s]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_independent_of_each_other() {
        let a = Stream::new(1, 0, 0, Purpose::PING_JITTER);
        let b = Stream::new(1, 1, 0, Purpose::PING_JITTER);
        let c = Stream::new(1, 0, 1, Purpose::PING_JITTER);
        let d = Stream::new(1, 0, 0, Purpose::SONAR_NOISE);
        let e = Stream::new(2, 0, 0, Purpose::PING_JITTER);
        for k in 0..100 {
            let x = a.bits(k);
            assert_ne!(x, b.bits(k));
            assert_ne!(x, c.bits(k));
            assert_ne!(x, d.bits(k));
            assert_ne!(x, e.bits(k));
        }
    }

    #[test]
    fn normal_pairs_are_standard_and_uncorrelated() {
        let s = Stream::new(7, 1, 0, Purpose::USER);
        let n = 100_000u64;
        let (mut m, mut v, mut cross) = ([0.0f64; 2], [0.0f64; 2], 0.0f64);
        for k in 0..n {
            let p = s.normal_pair_f32(k);
            assert_eq!(p[0], s.normal_f32(k), "the first half is normal_f32");
            for i in 0..2 {
                m[i] += p[i] as f64;
                v[i] += (p[i] as f64).powi(2);
            }
            cross += p[0] as f64 * p[1] as f64;
        }
        let nf = n as f64;
        for i in 0..2 {
            // standard errors: mean 0.003, variance 0.0045
            assert!((m[i] / nf).abs() < 0.015, "mean {}", m[i] / nf);
            assert!((v[i] / nf - 1.0).abs() < 0.02, "variance {}", v[i] / nf);
        }
        assert!((cross / nf).abs() < 0.015, "correlation {}", cross / nf);
    }

    #[test]
    fn uniform_moments() {
        let s = Stream::new(42, 3, 2, Purpose::USER);
        let n = 100_000;
        let (mut sum, mut sq) = (0.0f64, 0.0f64);
        for k in 0..n {
            let u = s.unit_f64(k);
            assert!((0.0..1.0).contains(&u));
            sum += u;
            sq += u * u;
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        // Uniform: mean 1/2, variance 1/12; standard error of the mean 0.0009.
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "var {var}");
    }

    #[test]
    fn normal_moments() {
        let s = Stream::new(7, 0, NO_SONAR, Purpose::SONAR_NOISE);
        let n = 100_000;
        let (mut sum, mut sq) = (0.0f64, 0.0f64);
        for k in 0..n {
            let x = s.normal_f32(k) as f64;
            assert!(x.is_finite() && x.abs() < 6.0);
            sum += x;
            sq += x * x;
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.03, "var {var}");
    }

    #[test]
    fn up_to_is_inclusive_and_bounded() {
        let s = Stream::new(9, 9, 9, Purpose::USER);
        let mut seen = [false; 4];
        for k in 0..1000 {
            let v = s.up_to(k, 3);
            assert!(v <= 3);
            seen[v as usize] = true;
        }
        assert_eq!(seen, [true; 4]);
        assert_eq!(s.up_to(5, 0), 0);
    }
}
