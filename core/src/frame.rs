//! The beacon frame format of `FRAME.md`, version 1: the contract between a beacon and every receiver.
//!
//! Three modes:
//! - [`Mode::Manchester`]: `SYNC` (`1 1 1 0 0 0`) + Manchester(ID, 16 bits) + Manchester(CRC-8/SMBUS, 8 bits),
//!   54 chips a frame, back to back. Data bit 0 is sent as chips `1 0`, bit 1 as `0 1` (IEEE 802.3).
//! - [`Mode::NrzPattern`]: one `P`-bit pattern (P a multiple of 4, 8..=64) repeated forever, one chip per bit,
//!   known up to rotation; its canonical form is the lexicographically smallest rotation.
//! - [`Mode::Tone`]: a 50 % square wave whose frequency (1000..=8000 Hz) is the identity.
//!
//! Written forms: `0x1234`, `p:0f3a9c55`, `f:2500` ([`BeaconId`] parses and prints all three).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// The six sync chips that open every Manchester frame: a run of three, which valid Manchester never holds.
pub const SYNC_CHIPS: [u8; 6] = [1, 1, 1, 0, 0, 0];
/// Chips in one Manchester frame: 6 sync + 2 x (16 ID bits + 8 CRC bits).
pub const MANCHESTER_FRAME_CHIPS: usize = 54;
/// Data bits in one Manchester frame (ID then CRC).
pub const MANCHESTER_FRAME_BITS: usize = 24;
/// The default chip rate, chips per second.
pub const DEFAULT_CHIP_RATE_HZ: f64 = 4000.0;
/// Allowed chip rates for `manchester` and `nrz-pattern`, chips per second.
pub const CHIP_RATE_RANGE_HZ: (f64, f64) = (1000.0, 8000.0);
/// Allowed tone frequencies, hertz.
pub const TONE_RANGE_HZ: (f64, f64) = (1000.0, 8000.0);
/// The default pattern length of `nrz-pattern` beacons, in bits.
pub const DEFAULT_PATTERN_BITS: usize = 32;

/// Errors of the frame codec: malformed written IDs and invalid patterns.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("beacon ID {0:?} is not of the form 0x1234, p:0f3a9c55 or f:2500")]
    Malformed(String),
    #[error("beacon ID 0x{0:04x} is reserved (0x0000 and 0xffff are never valid)")]
    ReservedId(u16),
    #[error("pattern length {0} is not a multiple of 4 from 8 to 64")]
    PatternLength(usize),
    #[error("pattern is all zeros or all ones")]
    PatternConstant,
    #[error("pattern repeats with a period shorter than its length")]
    PatternPeriodic,
    #[error("tone frequency {0} Hz is outside 1000 to 8000 Hz")]
    ToneRange(u32),
    #[error("unknown mode {0:?}: expected manchester, nrz-pattern or tone")]
    UnknownMode(String),
}

/// How a beacon modulates its LED.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    #[default]
    Manchester,
    NrzPattern,
    Tone,
}

impl Mode {
    pub const ALL: [Self; 3] = [Self::Manchester, Self::NrzPattern, Self::Tone];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Manchester => "manchester",
            Self::NrzPattern => "nrz-pattern",
            Self::Tone => "tone",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Mode {
    type Err = FrameError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| FrameError::UnknownMode(s.chars().take(40).collect()))
    }
}

/// A pattern of `len` bits, most significant (first sent) bit in bit `len - 1` of `bits`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Pattern {
    bits: u64,
    len: u8,
}

impl Pattern {
    /// A pattern from its bits (first sent in the most significant of `len` bits), checked against FRAME.md
    /// and put in canonical rotation.
    pub fn new(bits: u64, len: usize) -> Result<Self, FrameError> {
        if !(8..=64).contains(&len) || len % 4 != 0 {
            return Err(FrameError::PatternLength(len));
        }
        let bits = bits & mask(len);
        if bits == 0 || bits == mask(len) {
            return Err(FrameError::PatternConstant);
        }
        let raw = Self { bits, len: len as u8 };
        if raw.smallest_period() != len {
            return Err(FrameError::PatternPeriodic);
        }
        Ok(raw.canonical())
    }

    /// A pattern from chips (0 or 1, first sent first).
    pub fn from_chips(chips: &[u8]) -> Result<Self, FrameError> {
        if chips.len() > 64 {
            return Err(FrameError::PatternLength(chips.len()));
        }
        let bits = chips.iter().fold(0u64, |acc, &c| (acc << 1) | u64::from(c & 1));
        Self::new(bits, chips.len())
    }

    pub fn len(self) -> usize {
        usize::from(self.len)
    }

    pub fn is_empty(self) -> bool {
        self.len == 0
    }

    pub fn bits(self) -> u64 {
        self.bits
    }

    /// The chips of one period, first sent first.
    pub fn chips(self) -> impl Iterator<Item = u8> {
        let len = self.len();
        (0..len).map(move |i| ((self.bits >> (len - 1 - i)) & 1) as u8)
    }

    /// The rotation by `k` chips to the left (the pattern as heard starting `k` chips later).
    fn rotated(self, k: usize) -> Self {
        let len = self.len();
        let k = k % len;
        if k == 0 {
            return self;
        }
        let bits = ((self.bits << k) | (self.bits >> (len - k))) & mask(len);
        Self { bits, len: self.len }
    }

    /// The lexicographically smallest rotation: for equal length, the smallest integer.
    fn canonical(self) -> Self {
        (0..self.len()).map(|k| self.rotated(k)).min().unwrap_or(self)
    }

    fn smallest_period(self) -> usize {
        let len = self.len();
        (1..=len).filter(|p| len % p == 0).find(|&p| self.rotated(p) == self).unwrap_or(len)
    }
}

fn mask(len: usize) -> u64 {
    if len >= 64 { u64::MAX } else { (1u64 << len) - 1 }
}

/// A beacon's identity in any of the three modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BeaconId {
    /// A Manchester beacon's 16-bit ID (never 0x0000 or 0xffff).
    Manchester(u16),
    /// An `nrz-pattern` beacon's pattern in canonical rotation.
    Pattern(Pattern),
    /// A tone beacon's frequency, whole hertz.
    Tone(u32),
}

impl BeaconId {
    /// A Manchester ID, refusing the reserved values.
    pub fn manchester(id: u16) -> Result<Self, FrameError> {
        if id == 0 || id == u16::MAX {
            return Err(FrameError::ReservedId(id));
        }
        Ok(Self::Manchester(id))
    }

    /// A tone ID from a measured frequency: rounded to the nearest 10 Hz, as FRAME.md writes it.
    pub fn tone_from_measured(frequency_hz: f64) -> Self {
        Self::Tone(((frequency_hz / 10.0).round() * 10.0).max(0.0) as u32)
    }

    pub fn mode(self) -> Mode {
        match self {
            Self::Manchester(_) => Mode::Manchester,
            Self::Pattern(_) => Mode::NrzPattern,
            Self::Tone(_) => Mode::Tone,
        }
    }
}

impl fmt::Display for BeaconId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Manchester(id) => write!(f, "0x{id:04x}"),
            Self::Pattern(p) => write!(f, "p:{:0width$x}", p.bits, width = p.len() / 4),
            Self::Tone(hz) => write!(f, "f:{hz}"),
        }
    }
}

impl FromStr for BeaconId {
    type Err = FrameError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let malformed = || FrameError::Malformed(s.chars().take(40).collect());
        let all_hex = |h: &str| !h.is_empty() && h.bytes().all(|b| b.is_ascii_hexdigit());
        if let Some(hex) = s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
            if hex.len() != 4 || !all_hex(hex) {
                return Err(malformed());
            }
            let id = u16::from_str_radix(hex, 16).map_err(|_| malformed())?;
            return Self::manchester(id);
        }
        if let Some(hex) = s.strip_prefix("p:") {
            if !all_hex(hex) || hex.len() > 16 {
                return Err(malformed());
            }
            let bits = u64::from_str_radix(hex, 16).map_err(|_| malformed())?;
            return Pattern::new(bits, hex.len() * 4).map(Self::Pattern);
        }
        if let Some(hz) = s.strip_prefix("f:") {
            if hz.is_empty() || !hz.bytes().all(|b| b.is_ascii_digit()) {
                return Err(malformed());
            }
            let hz: u32 = hz.parse().map_err(|_| malformed())?;
            if !(1000..=8000).contains(&hz) {
                return Err(FrameError::ToneRange(hz));
            }
            return Ok(Self::Tone(hz));
        }
        Err(malformed())
    }
}

impl Serialize for BeaconId {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for BeaconId {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        /// Parses the written form where it lies, without copying it (a survey holds millions).
        struct Written;
        impl serde::de::Visitor<'_> for Written {
            type Value = BeaconId;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a beacon ID such as \"0x1234\", \"p:0f3a9c55\" or \"f:2500\"")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<BeaconId, E> {
                s.parse().map_err(E::custom)
            }
        }
        deserializer.deserialize_str(Written)
    }
}

/// CRC-8/SMBUS: polynomial 0x07, initial 0x00, no reflection, final XOR 0x00.
pub fn crc8(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |crc, &b| (0..8).fold(crc ^ b, |c, _| if c & 0x80 != 0 { (c << 1) ^ 0x07 } else { c << 1 }))
}

/// The CRC of a Manchester frame: CRC-8 over the two ID bytes, big-endian.
pub fn frame_crc(id: u16) -> u8 {
    crc8(&id.to_be_bytes())
}

/// The 24 data bits of a frame (ID then CRC), most significant first, in the low 24 bits.
pub fn frame_word(id: u16) -> u32 {
    (u32::from(id) << 8) | u32::from(frame_crc(id))
}

/// The 54 chips of one Manchester frame of `id`.
pub fn manchester_frame_chips(id: u16) -> [u8; MANCHESTER_FRAME_CHIPS] {
    let mut chips = [0u8; MANCHESTER_FRAME_CHIPS];
    chips[..6].copy_from_slice(&SYNC_CHIPS);
    let word = frame_word(id);
    for i in 0..MANCHESTER_FRAME_BITS {
        let bit = (word >> (MANCHESTER_FRAME_BITS - 1 - i)) & 1;
        // bit 0 -> chips 1 0, bit 1 -> chips 0 1
        chips[6 + 2 * i] = (1 - bit) as u8;
        chips[7 + 2 * i] = bit as u8;
    }
    chips
}

/// Reads a decoded 24-bit word: the ID if its CRC matches and it is not reserved.
pub fn check_frame_word(word: u32) -> Option<u16> {
    let id = (word >> 8) as u16;
    let crc = (word & 0xff) as u8;
    (crc == frame_crc(id) && id != 0 && id != u16::MAX).then_some(id)
}

/// The chips of one period of a beacon, for the modes that have chips (`tone` has none).
pub fn beacon_chips(id: BeaconId) -> Option<Vec<u8>> {
    match id {
        BeaconId::Manchester(id) => Some(manchester_frame_chips(id).to_vec()),
        BeaconId::Pattern(p) => Some(p.chips().collect()),
        BeaconId::Tone(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_check_vectors() {
        assert_eq!(crc8(b"123456789"), 0xf4);
        assert_eq!(frame_crc(0x1234), 0xf1);
        assert_eq!(frame_crc(0xbeef), 0x1a);
    }

    #[test]
    fn manchester_frame_layout() {
        let chips = manchester_frame_chips(0x1234);
        assert_eq!(&chips[..6], &SYNC_CHIPS);
        // 0x1234 starts with bits 0 0 0 1: chips 10 10 10 01
        assert_eq!(&chips[6..14], &[1, 0, 1, 0, 1, 0, 0, 1]);
        // No run of three equal chips in the data: only the sync holds one.
        for w in chips[6..].windows(3) {
            assert!(!(w[0] == w[1] && w[1] == w[2]), "run of three in the data");
        }
        assert_eq!(check_frame_word(frame_word(0x1234)), Some(0x1234));
        assert_eq!(check_frame_word(frame_word(0x1234) ^ 0x100), None);
        assert_eq!(check_frame_word(frame_word(0)), None);
    }

    #[test]
    fn written_forms_round_trip() {
        for s in ["0x1234", "0xbeef", "p:0f3a9c55", "f:2500", "p:0f"] {
            let id: BeaconId = s.parse().unwrap();
            assert_eq!(id.to_string(), s);
        }
        assert_eq!("0xBEEF".parse::<BeaconId>().unwrap().to_string(), "0xbeef");
        for bad in ["", "0x", "0x123", "0x12345", "0xzzzz", "1234", "p:", "p:0", "f:", "f:abc", "p:0g"] {
            assert!(bad.parse::<BeaconId>().is_err(), "{bad:?} should not parse");
        }
        assert_eq!("0x0000".parse::<BeaconId>(), Err(FrameError::ReservedId(0)));
        assert_eq!("0xffff".parse::<BeaconId>(), Err(FrameError::ReservedId(0xffff)));
        assert_eq!("f:900".parse::<BeaconId>(), Err(FrameError::ToneRange(900)));
        assert_eq!("p:00000000".parse::<BeaconId>(), Err(FrameError::PatternConstant));
        assert_eq!("p:55555555".parse::<BeaconId>(), Err(FrameError::PatternPeriodic));
    }

    #[test]
    fn patterns_are_canonical_under_rotation() {
        let p = Pattern::new(0x0f3a9c55, 32).unwrap();
        for k in 0..32 {
            let rotated = p.rotated(k);
            assert_eq!(Pattern::new(rotated.bits, 32).unwrap(), p);
        }
        // A rotation that is not canonical is printed canonically.
        let id = BeaconId::Pattern(Pattern::new(0xf3a9c550, 32).unwrap());
        assert_eq!(id.to_string(), "p:0f3a9c55");
        let from_chips = Pattern::from_chips(&[1, 1, 0, 0]);
        assert_eq!(from_chips, Err(FrameError::PatternLength(4)));
        assert_eq!(Pattern::from_chips(&[1, 1, 1, 0, 0, 0, 1, 0]).unwrap().bits(), 0b0001_0111);
    }

    #[test]
    fn tone_ids_round_to_ten_hertz() {
        assert_eq!(BeaconId::tone_from_measured(2504.9).to_string(), "f:2500");
        assert_eq!(BeaconId::tone_from_measured(2505.1).to_string(), "f:2510");
    }

    #[test]
    fn modes_parse_and_print() {
        for m in Mode::ALL {
            assert_eq!(m.as_str().parse::<Mode>().unwrap(), m);
        }
        assert!("nrz".parse::<Mode>().is_err());
    }
}
