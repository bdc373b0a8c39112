//! Sonar conventions: the four sonars, their order and their readings.

/// One of the copter's four MaxBotix sonars (I2C 0x71..0x74, firmware-facts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Sonar {
    /// Looks along +x (forward).
    Front = 0,
    /// Looks along +y (right).
    Right = 1,
    /// Looks along -x (backwards).
    Back = 2,
    /// Looks along -y (left).
    Left = 3,
}

impl Sonar {
    /// All four, in the firmware's order (front, right, back, left).
    pub const ALL: [Sonar; 4] = [Sonar::Front, Sonar::Right, Sonar::Back, Sonar::Left];

    /// The sonar with this index (0..4); indices wrap modulo 4.
    pub const fn from_index(i: usize) -> Sonar {
        Sonar::ALL[i % 4]
    }

    /// This sonar's index (0..4).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The sonar looking the other way.
    pub const fn opposite(self) -> Sonar {
        Sonar::from_index(self.index() + 2)
    }

    /// The unit vector the sonar looks along, in the body frame (x forward, y right).
    pub const fn axis(self) -> [f32; 2] {
        match self {
            Sonar::Front => [1.0, 0.0],
            Sonar::Right => [0.0, 1.0],
            Sonar::Back => [-1.0, 0.0],
            Sonar::Left => [0.0, -1.0],
        }
    }

    /// The sonar's name in lower case.
    pub const fn name(self) -> &'static str {
        match self {
            Sonar::Front => "front",
            Sonar::Right => "right",
            Sonar::Back => "back",
            Sonar::Left => "left",
        }
    }
}

/// One value per sonar, indexed by [`Sonar`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SonarArray<T> {
    /// The values in the order front, right, back, left.
    pub values: [T; 4],
}

impl<T: Copy> SonarArray<T> {
    /// The same value for all four sonars.
    pub const fn splat(v: T) -> Self {
        SonarArray { values: [v; 4] }
    }

    /// From the values in the order front, right, back, left.
    pub const fn new(front: T, right: T, back: T, left: T) -> Self {
        SonarArray {
            values: [front, right, back, left],
        }
    }

    /// The value of one sonar.
    pub fn get(&self, s: Sonar) -> T {
        self.values[s.index()]
    }

    /// Sets the value of one sonar.
    pub fn set(&mut self, s: Sonar, v: T) {
        self.values[s.index()] = v;
    }
}

impl<T> core::ops::Index<Sonar> for SonarArray<T> {
    type Output = T;
    fn index(&self, s: Sonar) -> &T {
        &self.values[s as usize]
    }
}

impl<T> core::ops::IndexMut<Sonar> for SonarArray<T> {
    fn index_mut(&mut self, s: Sonar) -> &mut T {
        &mut self.values[s as usize]
    }
}

/// The MaxBotix I2CXL sonar's reporting range and resolution (model section 1, datasheet).
pub mod maxbotix {
    /// Shortest reported distance: 20 cm (closer objects read 20).
    pub const MIN_CM: u16 = 20;
    /// Longest reported distance: 765 cm (no echo reads 765).
    pub const MAX_CM: u16 = 765;
    /// Speed of sound the sensor assumes, m/s (343.2 m/s at 20 C, model section 2).
    pub const SPEED_OF_SOUND: f32 = 343.2;
    /// The end of the listening window, 2 x 7.65 m / c = 44.58 ms, rounded up (model 1).
    pub const LISTEN_WINDOW_US: u32 = 44_581;
    /// The blanking time, 2 x 0.20 m / c = 1.17 ms (model section 1).
    pub const BLANK_US: u32 = 1_166;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposite_and_axes() {
        assert_eq!(Sonar::Front.opposite(), Sonar::Back);
        assert_eq!(Sonar::Left.opposite(), Sonar::Right);
        for s in Sonar::ALL {
            let a = s.axis();
            let b = s.opposite().axis();
            assert_eq!([a[0] + b[0], a[1] + b[1]], [0.0, 0.0]);
            assert_eq!(Sonar::from_index(s.index()), s);
        }
    }

    #[test]
    fn listening_window_matches_range() {
        // 2 x 7.65 m at 343.2 m/s, in microseconds, hand-computed: 44580.4
        let t = 2.0 * 7.65 / 343.2 * 1e6;
        assert!((maxbotix::LISTEN_WINDOW_US as f64 - t) < 1.0);
        assert!((maxbotix::LISTEN_WINDOW_US as f64) >= t);
        let b = 2.0 * 0.20 / 343.2 * 1e6;
        assert!((maxbotix::BLANK_US as f64 - b).abs() < 1.0);
    }
}
