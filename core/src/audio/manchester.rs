//! The production decoder of `manchester` beacons: streaming, one pass, allocation-free after construction.
//!
//! Samples become soft chips through the chip clock ([`super::chips`]). Frames are read from the chips:
//!
//! - Bits: for data bit `m` with chips `(c0, c1)`, `d_m = y_c0 - y_c1` (positive for bit 0 in normal
//!   polarity). Its pair sum `s_m = y_c0 + y_c1` holds no data (every Manchester bit has one chip on and one
//!   off), only twice the baseline, so the baseline's slope under the bit is `(s_{m+1} - s_{m-1}) / 8` a chip
//!   and `d_m + slope` is free of any baseline that is quadratic over three bits: mains flicker 20 dB above
//!   the beacon and AC-coupling droop leave only third-order residue. The first and last bits take their
//!   outer neighbour from the sync chips around the frame (`0 0` before, the next frame's `1 1` after), less
//!   their known data.
//! - Noise: the third difference `r_m = s_{m-1} - 3 s_m + 3 s_{m+1} - s_{m+2}` is data-free too and blind to
//!   a baseline curved like flicker; `sigma_d^2 = mean(r^2) / 20` estimates the noise on `d_m` (chip noise
//!   `sigma_c`: `var s = 2 sigma_c^2`, `var r = 20 var s`, `var d = 2 sigma_c^2`). Confidence is
//!   `prod_m (1 - Q(|d_m| / sigma_d))`.
//! - Sync: the six sync chips, less the baseline drawn by the cubic through the two bits before the frame
//!   and the first two bits, against `+1 +1 +1 -1 -1 -1`; its sign gives the polarity.
//!
//! A frame counts only by its CRC. Searching, the decoder tries every chip position; a frame that passes
//! clearly is held until a later frame, a whole number of frames on (within four, the frames between failing
//! their CRC, as another beacon a few dB away makes them), passes as clearly with the same ID, and only then
//! are both reported, as is a frame of another ID while locked (noise passes one CRC in 256, twice at the right
//! spacing with the same ID practically never). A first frame with a clearer rival reading a bit or two
//! away, of another ID, is that frame read off its place, and is dropped. Locked, it reads every 54 chips; a
//! frame that fails while the beacon is still there is reported as bad, and three misses in a row return it
//! to searching.
//!
//! Two beacons 0 to 3 dB apart spoil each other's frames: the stronger's bits read from `1 - a` to `1 + a`
//! of their swing (`a` the weaker's share of it), so its frames pass their CRC but rarely read clearly, and
//! a phantom the two make reads as clearly. Such a pair of frames begins a trial lock: the beacon is
//! cancelled, so that the stage below finds the other, but nothing is reported until two frames in a row
//! read clearly less what the stages below cancel (within 16 frames, else the trial ends). A real beacon
//! then reads clean; a phantom, less a real beacon, does not. Within a dB, the other a chip off the bits,
//! the baseline's slope (drawn from pair sums that then hold the other's chips) takes the last of the
//! margin, and a trial may also begin and go on from the plain bits `d_m` ([`read_raw_trial_frame`]).
//!
//! Stages: once a stage locks, the stage below reads the samples less its beacon ([`super::cancel`]), and
//! a locked stage reads its own frames less the beacons the stages below cancel (it reads each frame three
//! chips late and lets them catch up first), so two beacons a few dB apart do not spoil each other's frames
//! once both are found. Every beacon on one photodiode and amplifier reads with the same polarity: below the
//! first stage, a frame of the other polarity is what a cancelling left, not a beacon.

use super::cancel::{Cursor, Replica, Residual, residual_samples};
use super::chips::{ACQUIRE, Chip, ChipClock, ChipRing, Plain, SampleRing, Signal, TRACK, Window};
use super::flicker::FlickerCanceller;
use super::report::{Detection, RateMeter};
use super::tone::ToneDecoder;
use super::trace::{ChipMark, ChipSlicer};
use crate::frame::{BeaconId, MANCHESTER_FRAME_BITS, MANCHESTER_FRAME_CHIPS, check_frame_word};

const FRAME: u64 = MANCHESTER_FRAME_CHIPS as u64;
/// Chips before the frame that its reading uses (the last two bits of the previous frame).
const LEAD: u64 = 4;
/// Chips after the frame that its reading uses (the first two sync chips of the next frame).
const TRAIL: u64 = 2;
/// Chips read past a frame's last before it is read, so that the stages below, which read a chip or two
/// behind, can be brought up to cover it with their replicas (see [`Stage::pending`]).
const READ_DELAY: u64 = 3;
/// A new ID is reported once two of its frames read clearly ([`acceptable_first`]): the sync chips' swing must reach this share of
/// the frame's: two beacons 5 dB apart on clocks 116 ppm apart read as a third at 0.63 (one of 10,000 random
/// mixes, `core/tests/no_wrong_id.rs`; none at 0.7).
const ACQUIRE_MIN_SYNC: f64 = 0.7;
/// ... its bit SNR (`mean |d| / sigma_d`) this ...
const ACQUIRE_MIN_SNR: f64 = 2.0;
/// ... and every bit's `|d_m|` this share of the frame's mean.
const ACQUIRE_MIN_BIT: f64 = 0.3;
/// A frame on its way to a trial lock ([`acceptable_trial`]) needs a sync of at least this share of the
/// frame's swing, ...
const TRIAL_MIN_SYNC: f64 = 0.5;
/// ... every bit this share of the mean (a beacon 3 dB over another on its own clock reads bits from about
/// 0.3 of the mean up; 1 dB over, 0.1 up; a frame read from its plain bits, [`read_raw_trial_frame`], is
/// not asked this) ...
const TRIAL_MIN_BIT: f64 = 0.1;
/// ... and this bit SNR.
const TRIAL_MIN_SNR: f64 = 1.5;
/// Frames a trial lock may last without being proven (two frames in a row that read clearly, or a clear
/// first frame confirmed by a clear one within [`CONFIRM_WITHIN_FRAMES`]).
const TRIAL_FRAMES: u8 = 16;
/// Misses in a row that end a lock.
const MAX_MISSES: u32 = 3;
/// A first frame is confirmed by one of the next this many frames, at its place (a whole number of frames
/// on), reading as clearly with the same ID, while those between fail their CRC.
const CONFIRM_WITHIN_FRAMES: u32 = 4;
/// A stage below the first, which searches the residual for as long as no beacon is left there, tries one
/// chip in this many as a frame's start (coprime with the frame's 54 chips): a fifth of the cost, and a
/// beacon that appears found within 5 frames of where it would be otherwise (67 ms at 4000 chips/s) ...
const SEARCH_STRIDE_BELOW: u64 = 5;
/// ... once it has searched this long in vain, seconds; before, every chip, so a beacon lost when the stage
/// above stumbled (and this one restarted) is found again at once.
const FULL_SEARCH_S: f64 = 1.0;
/// After that first second in vain, such a stage listens in turns: it sleeps at most this long, frames
/// (0.97 s at 4000 chips/s; its clock stopped, which is most of its cost), ...
const SLEEP_FRAMES: f64 = 72.0;
/// ... then wakes at a chip boundary of the stage above and searches this long before it sleeps again. A
/// receiver under one lamp pays a seventh of a stage below, not a whole one. Counted in frames, so that a
/// slow chip rate still gets frames enough to be found (the clock pulls in within a few frames, the strided
/// search finds a first frame within five more, and its confirmation takes one to four).
const LISTEN_FRAMES: f64 = 12.0;
/// It wakes early, at the frame the stage above reads, when what that stage's replica leaves of its chips
/// ([`Replica::residual_power`]) has grown this many times (1.5 dB) over what it left when this stage went
/// to sleep: a lamp coming into range under one already heard shows there long before it can be decoded (at
/// a chip SNR of -3 dB it adds half the noise), so it is listened for as it comes, each time the residual
/// has grown so again, and found within a few frames of being decodable, not within a sleep. (Four 60 s
/// walks through the demo office track as with sleeps of 24 frames: the medians' mean 0.95 m by weighted
/// kNN, 0.31 m by GP Bayes, against 0.94 and 0.31 m.)
const WAKE_RISE: f64 = std::f64::consts::SQRT_2;

/// What reading 54 chips as a frame gave.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FrameRead {
    /// The decoded ID if the CRC matched and the ID is not reserved.
    id: Option<u16>,
    /// Sync correlation over `3 a`: near +1 or -1 (inverted) for a real frame.
    sync: f64,
    /// Mean `|d_m|`: the on-minus-off level.
    amplitude: f64,
    /// Noise on `d_m`.
    sigma: f64,
    /// The probability that every bit was read right (0 when the CRC fails: not worked out).
    confidence: f64,
    /// The weakest bit, `min |d_m|` over the mean: near 1 for a frame read in the right place, near 0 for
    /// one read a chip off (half its "bits" then straddle two real ones and hold equal chips).
    weakest: f64,
    /// Read from the plain bits `d_m`, not less the baseline's slope ([`read_raw_trial_frame`]): never clear.
    raw: bool,
}

impl FrameRead {
    fn snr(&self) -> f64 {
        self.amplitude / self.sigma.max(1e-30)
    }

    /// Whether the chips look like a frame of a beacon of about `amplitude`, readable or not.
    fn is_present(&self, amplitude: f64) -> bool {
        self.sync.abs() > 0.4 && self.amplitude > 0.4 * amplitude && self.snr() > 1.0
    }
}

/// Reads the frame whose first sync chip is chip `j` (chips `j - LEAD .. j + 54 + TRAIL` must be in the
/// ring).
fn read_frame(chips: &ChipRing, j: u64) -> FrameRead {
    FrameBits::of(chips, j).read()
}

/// As [`read_frame`], but only a frame that passes its CRC: a search reads thousands that do not, and
/// their noise and clarity are never looked at.
fn read_valid_frame(chips: &ChipRing, j: u64) -> Option<FrameRead> {
    let bits = FrameBits::of(chips, j);
    bits.id.map(|_| bits.read())
}

/// As [`read_valid_frame`], or else the frame read from its plain bits `d_m` if they pass the CRC: a
/// beacon a dB or less over another of its rate, the other a chip off its bits, reads its bits from
/// `1 - a` of its swing up, and the baseline's slope, drawn from pair sums that then hold the other's
/// chips, takes up to `a / 4` more; the plain bits keep that margin (two lamps of the demo room 0.6 dB
/// apart, by themselves: 36 frames of the stronger pass their CRC in 2 s so, 6 less the slope). Such a
/// read may only begin or keep a trial lock, whose beacon is reported once a frame, less the stages below,
/// reads clearly.
fn read_raw_trial_frame(chips: &ChipRing, j: u64) -> Option<FrameRead> {
    let bits = FrameBits::of(chips, j).or_plain();
    bits.id.map(|_| bits.read())
}

/// As [`read_frame`], but read from the plain bits where [`read_raw_trial_frame`] would be: for a frame that
/// may keep a trial going.
fn read_trial_frame(chips: &ChipRing, j: u64) -> FrameRead {
    FrameBits::of(chips, j).or_plain().read()
}

/// A frame's bits, corrected for the baseline, and the word they make (in the copy a plain-bit read makes,
/// [`FrameBits::or_plain`], `corrected` holds the plain bits).
struct FrameBits {
    /// `d_m`.
    d: [f64; MANCHESTER_FRAME_BITS],
    /// `d_m` less the baseline's slope.
    corrected: [f64; MANCHESTER_FRAME_BITS],
    /// The pair sums `s_m`.
    s: [f64; MANCHESTER_FRAME_BITS],
    sync_sum: f64,
    id: Option<u16>,
    /// `corrected` holds the plain bits.
    plain: bool,
}

impl FrameBits {
    fn of(chips: &ChipRing, j: u64) -> Self {
        let y = |k: u64| chips.value(k);
        let mut d = [0.0f64; MANCHESTER_FRAME_BITS];
        let mut s = [0.0f64; MANCHESTER_FRAME_BITS];
        for m in 0..MANCHESTER_FRAME_BITS {
            let c0 = j + 6 + 2 * m as u64;
            d[m] = y(c0) - y(c0 + 1);
            s[m] = y(c0) + y(c0 + 1);
        }
        let last = MANCHESTER_FRAME_BITS - 1;
        let mut corrected = [0.0f64; MANCHESTER_FRAME_BITS];
        for m in 1..last {
            corrected[m] = d[m] + (s[m + 1] - s[m - 1]) / 8.0;
        }
        let interior_amplitude = corrected[1..last].iter().map(|v| v.abs()).sum::<f64>() / (last - 1) as f64;
        let z = sync_chips(chips, j);
        let sync_sum = z[0] + z[1] + z[2] - z[3] - z[4] - z[5];
        // The edge bits' slopes reach into the sync chips around the frame, whose data is known: the last two
        // sync chips are off (`0 0`), the next frame's first two on (`1 1`).
        let polarity = if sync_sum < 0.0 { -1.0 } else { 1.0 };
        let sync_before = y(j + 4) + y(j + 5) + polarity * interior_amplitude;
        let sync_after = y(j + FRAME) + y(j + FRAME + 1) - polarity * interior_amplitude;
        corrected[0] = d[0] + (s[1] - sync_before) / 8.0;
        corrected[last] = d[last] + (sync_after - s[last - 1]) / 8.0;
        // The polarity is the sync's sign (its swing, the mean `|d|`, is never negative).
        let inverted = sync_sum < 0.0;
        let word = corrected.iter().fold(0u32, |word, &v| (word << 1) | u32::from((v < 0.0) != inverted));
        Self { d, corrected, s, sync_sum, id: check_frame_word(word), plain: false }
    }

    /// These bits, or, where they fail the CRC and the plain bits `d_m` pass it, the plain bits.
    fn or_plain(self) -> Self {
        if self.id.is_some() {
            return self;
        }
        let inverted = self.sync_sum < 0.0;
        let word = self.d.iter().fold(0u32, |word, &v| (word << 1) | u32::from((v < 0.0) != inverted));
        match check_frame_word(word) {
            Some(id) => Self { corrected: self.d, id: Some(id), plain: true, ..self },
            None => self,
        }
    }

    /// The frame's amplitude, noise, sync, clarity and (for one that passes its CRC) confidence.
    fn read(&self) -> FrameRead {
        let Self { corrected, s, sync_sum, id, plain, .. } = self;
        let last = MANCHESTER_FRAME_BITS - 1;
        let residual_power =
            (1..last - 1).map(|m| (s[m - 1] - 3.0 * s[m] + 3.0 * s[m + 1] - s[m + 2]).powi(2)).sum::<f64>()
                / (last - 2) as f64;
        let sigma = (residual_power / 20.0).sqrt();
        let amplitude = corrected.iter().map(|v| v.abs()).sum::<f64>() / MANCHESTER_FRAME_BITS as f64;
        let sync = sync_sum / (3.0 * amplitude).max(1e-30);
        // Only a frame that passes its CRC is reported with its confidence.
        let confidence = match id {
            Some(_) => {
                let per_sigma = 1.0 / sigma.max(1e-30);
                corrected.iter().map(|v| 1.0 - q_function(v.abs() * per_sigma)).product()
            }
            None => 0.0,
        };
        let weakest = corrected.iter().map(|v| v.abs()).fold(f64::INFINITY, f64::min) / amplitude.max(1e-30);
        FrameRead { id: *id, sync, amplitude, sigma, confidence, weakest, raw: *plain }
    }
}

/// Lagrange weights of the cubic through bit centres `-3, -1, 7, 9` (chips from the sync's start),
/// evaluated at the six sync chips' centres `0.5 .. 5.5`.
const SYNC_BASELINE_WEIGHTS: [[f64; 4]; 6] = {
    const NODES: [f64; 4] = [-3.0, -1.0, 7.0, 9.0];
    let mut w = [[0.0; 4]; 6];
    let mut i = 0;
    while i < 6 {
        let u = i as f64 + 0.5;
        let mut n = 0;
        while n < 4 {
            let mut p = 1.0;
            let mut m = 0;
            while m < 4 {
                if m != n {
                    p *= (u - NODES[m]) / (NODES[n] - NODES[m]);
                }
                m += 1;
            }
            w[i][n] = p;
            n += 1;
        }
        i += 1;
    }
    w
};

/// The six sync chips of the frame at `j`, less the baseline under them.
fn sync_chips(chips: &ChipRing, j: u64) -> [f64; 6] {
    let pair = |k: u64| 0.5 * (chips.value(k) + chips.value(k + 1));
    let nodes = [pair(j - 4), pair(j - 2), pair(j + 6), pair(j + 8)];
    let mut z = [0.0; 6];
    for (i, (z, w)) in z.iter_mut().zip(&SYNC_BASELINE_WEIGHTS).enumerate() {
        let baseline: f64 = w.iter().zip(&nodes).map(|(w, b)| w * b).sum();
        *z = chips.value(j + i as u64) - baseline;
    }
    z
}

/// The tail probability of the standard normal, `Q(x) = erfc(x / sqrt 2) / 2`, for `x >= 0`
/// (Abramowitz and Stegun 7.1.26, absolute error below 1.5e-7).
pub fn q_function(x: f64) -> f64 {
    if x > 8.5 {
        return 0.0; // below 1e-17: nothing a probability of success can show
    }
    let z = x * std::f64::consts::FRAC_1_SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    0.5 * poly * (-z * z).exp()
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Trying every chip position.
    Search,
    /// One good frame at chip `at`, waiting for a frame at `next` (a whole number of frames on) to confirm
    /// it, `waited` frames having failed their CRC since; `clear` if the frame was clear enough to begin a
    /// beacon on its own ([`acceptable_first`]), not only a trial ([`acceptable_trial`]).
    Candidate { next: u64, at: u64, id: u16, first: Detection, waited: u8, clear: bool },
    /// Reading every 54 chips; `inverted` is the polarity its frames read with. On `trial`, the beacon is
    /// cancelled for the stages below but not reported until two frames in a row read clearly, less what
    /// they cancel (or a clear first frame is confirmed by a clear one, as a candidate would be).
    Locked { next: u64, id: u16, amplitude: f64, misses: u32, inverted: bool, trial: Option<Trial> },
}

/// A trial lock: frames it may still last, the last frame if it read clearly, and the candidate's first
/// frame if that read clearly, with the last frame start that may confirm it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Trial {
    left: u8,
    clear: Option<Detection>,
    first: Option<(Detection, u64)>,
}

impl State {
    /// The beacon cancelled: locked, or on trial.
    fn locked_id(&self) -> Option<u16> {
        self.lock().map(|(id, _)| id)
    }

    /// The beacon cancelled and where its next frame starts.
    fn lock(&self) -> Option<(u16, u64)> {
        match *self {
            Self::Locked { id, next, .. } => Some((id, next)),
            _ => None,
        }
    }

    /// The beacon cancelled and reported: locked, not on trial.
    fn proven_id(&self) -> Option<u16> {
        match *self {
            Self::Locked { id, trial: None, .. } => Some(id),
            _ => None,
        }
    }
}

/// Beacons one decoder cancels by default: the stages below the first.
pub const DEFAULT_CANCELLATIONS: usize = 4;
/// The most it takes.
pub const MAX_CANCELLATIONS: usize = 8;
const MAX_STAGES: usize = MAX_CANCELLATIONS + 1;
/// Samples handed to the stages at a time: the replicas keep a piece's worth of chips for the stages below.
const PIECE: usize = 1024;

/// One decoding stage: a chip clock over the samples less the replicas of the stages above, a frame reader,
/// and the replica of what it locks onto, for the stages below.
#[derive(Debug, Clone)]
struct Stage {
    /// Whether the stage runs: the first always, the others while every stage above cancels a beacon and
    /// they are not asleep.
    running: bool,
    clock: ChipClock,
    chips: ChipRing,
    state: State,
    replica: Replica,
    /// This stage's place in each replica above.
    replica_cursors: [Cursor; MAX_STAGES],
    /// Where its search stands.
    search: SearchTimes,
    /// Asleep (below the first stage, having searched in vain), and how it wakes.
    asleep: Option<Asleep>,
    /// A frame's reading waits on the newest chip while the stages below catch up to it: a locked stage
    /// reads its frames less the beacons the stages below cancel, so that two beacons a few dB apart do not
    /// cost the stronger its frames.
    pending: bool,
    /// The chips of the frame being read, less the replicas of the stages below.
    cleaned: ChipRing,
    /// This stage's place in each replica below.
    lower_cursors: [Cursor; MAX_STAGES],
}

impl AsRef<Replica> for Stage {
    fn as_ref(&self) -> &Replica {
        &self.replica
    }
}

/// Where a stage's search stands.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SearchTimes {
    /// Frames that start before this sample are not searched (another stage may have reported them).
    from: f64,
    /// Below the first stage: where its search in vain began (it searches one chip in
    /// [`SEARCH_STRIDE_BELOW`] a full second on) ...
    vain_since: f64,
    /// ... and where it next goes to sleep while it still finds nothing.
    listen_until: f64,
}

impl SearchTimes {
    /// A search from sample `at` on, in full for [`FULL_SEARCH_S`] (at `fs` samples a second).
    fn starting(at: f64, fs: f64) -> Self {
        Self { from: at, vain_since: at, listen_until: at + FULL_SEARCH_S * fs }
    }
}

/// The sleep of a stage below the first that searched in vain: when it wakes at the latest, and what wakes it
/// early.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Asleep {
    /// Where it wakes at the latest, samples.
    until: f64,
    /// The residual power of the stage above when it went to sleep: it wakes early once that has grown
    /// [`WAKE_RISE`] times.
    floor: Option<f64>,
}

/// What a chip changed in a stage's cancelling, or what it waits for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Change {
    Locked,
    Unlocked,
    /// The stages below are to catch up to here before the stage reads a frame.
    CatchUp,
    /// The stage has searched in vain for as long as it listens, and sleeps.
    Sleep,
    /// The stage below wakes here.
    Wake,
}

impl Stage {
    fn new(samples_per_chip: f64, replica_entries: usize) -> Self {
        Self {
            running: false,
            clock: ChipClock::new(samples_per_chip),
            chips: ChipRing::new(2 * MANCHESTER_FRAME_CHIPS + 16),
            state: State::Search,
            replica: Replica::new(replica_entries),
            replica_cursors: [Cursor::default(); MAX_STAGES],
            search: SearchTimes { from: 0.0, vain_since: 0.0, listen_until: 0.0 },
            asleep: None,
            pending: false,
            cleaned: ChipRing::new(2 * MANCHESTER_FRAME_CHIPS + 16),
            lower_cursors: [Cursor::default(); MAX_STAGES],
        }
    }

    /// Starts the stage at `position` (a chip boundary of the stage above), reading the samples less the
    /// replicas of `uppers`, and searching them in full for [`FULL_SEARCH_S`].
    fn begin(&mut self, uppers: &[Stage], window: &Window<'_>, position: f64, fs: f64) {
        self.search = SearchTimes::starting(position, fs);
        self.restart(uppers, window, position);
    }

    /// Wakes the sleeping stage at `position` to search for [`LISTEN_FRAMES`], its search still in vain since
    /// it began.
    fn wake(&mut self, uppers: &[Stage], window: &Window<'_>, position: f64) {
        self.search.from = position;
        self.search.listen_until = position + LISTEN_FRAMES * FRAME as f64 * self.clock.nominal();
        self.restart(uppers, window, position);
    }

    /// Stops the stage: a stage above no longer cancels a beacon, or it goes to sleep.
    fn stop(&mut self) {
        self.running = false;
        self.asleep = None;
        self.replica.stop();
    }

    fn restart(&mut self, uppers: &[Stage], window: &Window<'_>, position: f64) {
        self.running = true;
        self.asleep = None;
        self.pending = false;
        self.state = State::Search;
        self.replica.stop();
        self.chips.clear();
        let cursors = &mut self.replica_cursors[..uppers.len()];
        for (c, upper) in cursors.iter_mut().zip(uppers) {
            *c = upper.replica.newest_cursor();
        }
        let mut signal = Residual { plain: Plain { window }, uppers, cursors, limit: position };
        let sum = signal.running_sum(position);
        self.clock = ChipClock::starting_at(self.clock.nominal(), position, sum);
    }
}

/// The streaming Manchester decoder.
#[derive(Debug, Clone)]
pub struct ManchesterDecoder {
    sample_rate_hz: f64,
    chip_rate_hz: f64,
    cancellations: usize,
    ring: SampleRing,
    stages: Vec<Stage>,
    rate: RateMeter,
    slicer: ChipSlicer,
    /// The residual trace: the next sample it gives, and its places in the replicas.
    residual_next: u64,
    residual_cursors: [Cursor; MAX_STAGES],
    /// Tone beacons heard too, on what is left once the Manchester beacons are cancelled.
    tones: Option<Box<Tones>>,
    /// Mains flicker, fitted on the first stage's chips (it is the same in every residual).
    flicker: FlickerCanceller,
    /// Beacons at other chip rates, heard in what this decoder leaves.
    below: Option<Box<Below>>,
}

/// A decoder at another chip rate reading the residual of the one above (every beacon it cancels taken
/// out), and the residual of the last push.
#[derive(Debug, Clone)]
struct Below {
    decoder: ManchesterDecoder,
    residual: Vec<f32>,
}

/// A tone decoder reading the residual, and the residual of the last push.
#[derive(Debug, Clone)]
struct Tones {
    decoder: ToneDecoder,
    residual: Vec<f32>,
}

impl ManchesterDecoder {
    /// A decoder that also cancels up to [`DEFAULT_CANCELLATIONS`] beacons to hear the ones under them.
    pub fn new(sample_rate_hz: f64, chip_rate_hz: f64) -> Self {
        Self::with_cancellations(sample_rate_hz, chip_rate_hz, DEFAULT_CANCELLATIONS)
    }

    /// A decoder that cancels up to `cancellations` beacons (at most [`MAX_CANCELLATIONS`]; 0 hears only
    /// the strongest of beacons on one clock).
    pub fn with_cancellations(sample_rate_hz: f64, chip_rate_hz: f64, cancellations: usize) -> Self {
        let cancellations = cancellations.min(MAX_CANCELLATIONS);
        let samples_per_chip = sample_rate_hz / chip_rate_hz;
        let reach = ChipClock::new(samples_per_chip).reach().ceil() as usize;
        let stages = cancellations + 1;
        // Each stage reads at most a chip and its reach behind the one above.
        // The samples of the past the slowest stage may still read.
        let keep = (stages + 2) * reach + 8;
        let ring = SampleRing::new(keep + PIECE + 4096);
        let replica_entries = ((PIECE + keep) as f64 / (samples_per_chip * 0.96)) as usize + 64;
        let mut stages: Vec<Stage> = (0..stages).map(|_| Stage::new(samples_per_chip, replica_entries)).collect();
        stages[0].running = true;
        Self {
            sample_rate_hz,
            chip_rate_hz,
            cancellations,
            ring,
            stages,
            rate: RateMeter::default(),
            slicer: ChipSlicer::default(),
            residual_next: 0,
            residual_cursors: [Cursor::default(); MAX_STAGES],
            tones: None,
            flicker: FlickerCanceller::new(sample_rate_hz),
            below: None,
        }
    }

    /// A decoder of beacons at `chip_rate_hz` and at each of `more_rates_hz`, each rate on its own clocks
    /// and decoded from what the rates before leave once their beacons are cancelled (a weaker rate is heard
    /// under a stronger; one listed before a stronger hears that one as noise).
    pub fn with_rates(sample_rate_hz: f64, chip_rate_hz: f64, more_rates_hz: &[f64], cancellations: usize) -> Self {
        let mut decoder = Self::with_cancellations(sample_rate_hz, chip_rate_hz, cancellations);
        if let Some((&next, rest)) = more_rates_hz.split_first() {
            let below = Self::with_rates(sample_rate_hz, next, rest, cancellations);
            decoder.below = Some(Box::new(Below { decoder: below, residual: Vec::with_capacity(PIECE + 4096) }));
        }
        decoder
    }

    /// Also hears tone beacons (`tones`): a tone decoder reads what is left once the Manchester beacons are
    /// cancelled, where a Manchester lamp's own harmonics no longer hide a tone under it.
    pub fn hearing_tones(mut self, tones: bool) -> Self {
        self.set_tones(tones);
        self
    }

    /// Gives the last decoder of the chain a tone decoder, or takes it away.
    fn set_tones(&mut self, tones: bool) {
        match self.below.as_mut() {
            Some(below) => below.decoder.set_tones(tones),
            None => {
                self.tones = tones.then(|| {
                    Box::new(Tones { decoder: ToneDecoder::new(self.sample_rate_hz, false), residual: Vec::new() })
                });
            }
        }
    }

    /// The chip rates of the decoders after this one.
    fn more_rates(&self) -> Vec<f64> {
        self.chain().skip(1).map(|d| d.chip_rate_hz).collect()
    }

    /// The decoders of the chain, this one first.
    fn chain(&self) -> impl Iterator<Item = &Self> {
        std::iter::successors(Some(self), |d| d.below.as_ref().map(|b| &b.decoder))
    }

    /// Forgets everything heard, as if new.
    pub fn reset(&mut self) {
        let tones = self.chain().any(|d| d.tones.is_some());
        *self = Self::with_rates(self.sample_rate_hz, self.chip_rate_hz, &self.more_rates(), self.cancellations)
            .hearing_tones(tones);
    }

    pub(crate) fn config(&self) -> super::ValidConfig {
        let more = self.more_rates();
        super::ValidConfig(super::DecoderConfig {
            chip_rate_hz: self.chip_rate_hz,
            cancellations: self.cancellations,
            tones: self.chain().any(|d| d.tones.is_some()),
            more_chip_rates: super::MoreChipRates::new(&more).unwrap_or_default(),
            ..super::DecoderConfig::new(self.sample_rate_hz)
        })
    }

    /// The chip rate measured over the good frames so far.
    pub fn chip_rate_hz(&self) -> Option<f64> {
        self.rate.rate_hz()
    }

    /// The chip rate measured over the good frames so far at each rate decoded, the first rate first.
    pub fn chip_rates_hz(&self) -> impl Iterator<Item = Option<f64>> + '_ {
        self.chain().map(Self::chip_rate_hz)
    }

    /// The beacons being cancelled now, strongest stage first (the first rate's, then the next rate's).
    pub fn cancelled(&self) -> impl Iterator<Item = BeaconId> + '_ {
        self.chain().flat_map(Self::cancelled_here)
    }

    /// The beacons this rate's stages cancel now.
    fn cancelled_here(&self) -> impl Iterator<Item = BeaconId> + '_ {
        self.stages[..self.stages_cancelling()]
            .iter()
            .filter(|s| s.running && s.replica.is_active())
            .filter_map(|s| s.state.proven_id())
            .map(BeaconId::Manchester)
    }

    /// The stages whose beacons are taken out of what the stages below, the tones and the next rate hear: all
    /// of them, or none with no cancelling (whose one stage keeps a replica only to aid its flicker fit).
    fn stages_cancelling(&self) -> usize {
        if self.cancellations == 0 { 0 } else { self.stages.len() }
    }

    /// Decodes more samples; detections are appended to `out` in time order.
    pub fn push(&mut self, samples: &[f32], out: &mut Vec<Detection>) {
        self.push_observed(samples, out, None, None);
    }

    /// As [`Self::push`], also appending every chip the first stage read to `chips`.
    pub fn push_traced(&mut self, samples: &[f32], out: &mut Vec<Detection>, chips: &mut Vec<ChipMark>) {
        let mut slicer = self.slicer;
        let mut observe = |chip: &Chip| {
            let high = slicer.slice(chip.value);
            chips.push(ChipMark {
                start_sample: chip.start,
                period_samples: chip.period,
                level: chip.value as f32,
                high,
            });
        };
        self.push_observed(samples, out, Some(&mut observe), None);
        self.slicer = slicer;
    }

    /// As [`Self::push`], also appending to `residual` the samples less the beacons the first `stages`
    /// stages cancel (what the stage below them hears; all of them for what is left once every beacon
    /// found is taken out), as far as those stages have read: a chip or two behind the input.
    pub fn push_residual(&mut self, samples: &[f32], out: &mut Vec<Detection>, residual: &mut Vec<f32>, stages: usize) {
        self.push_inner(samples, out, None, Some((residual, stages)));
    }

    /// As [`Self::push`], also appending to `residual` the samples less every beacon cancelled at every chip
    /// rate (what the last rate's tone decoder would hear), as far as the last rate's stages have read.
    pub fn push_residual_of_all(&mut self, samples: &[f32], out: &mut Vec<Detection>, residual: &mut Vec<f32>) {
        self.push_observed(samples, out, None, Some(residual));
    }

    /// Pushes `samples` through this rate and the rates after it; `last` takes what the last rate leaves.
    fn push_observed(
        &mut self,
        samples: &[f32],
        out: &mut Vec<Detection>,
        observe: Option<&mut dyn FnMut(&Chip)>,
        last: Option<&mut Vec<f32>>,
    ) {
        if let Some(mut below) = self.below.take() {
            let first_of_push = out.len();
            let stages = self.stages_cancelling();
            self.push_inner(samples, out, observe, Some((&mut below.residual, stages)));
            // What the rate below finds, it finds under every beacon this rate cancels.
            let above = self.cancelled_here().count();
            let first_new = out.len();
            below.decoder.push_observed(&below.residual, out, None, last);
            for d in &mut out[first_new..] {
                d.under = d.under.saturating_add(u8::try_from(above).unwrap_or(u8::MAX));
            }
            below.residual.clear();
            self.below = Some(below);
            // The rate below reads a chip or two behind this one.
            out[first_of_push..].sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
            return;
        }
        let stages = self.stages_cancelling();
        match (self.tones.take(), last) {
            (None, None) => self.push_inner(samples, out, observe, None),
            (None, Some(last)) => self.push_inner(samples, out, observe, Some((last, stages))),
            (Some(mut tones), last) => {
                self.push_inner(samples, out, observe, Some((&mut tones.residual, stages)));
                tones.decoder.push(&tones.residual, out);
                if let Some(last) = last {
                    last.extend_from_slice(&tones.residual);
                }
                tones.residual.clear();
                self.tones = Some(tones);
            }
        }
    }

    fn push_inner(
        &mut self,
        samples: &[f32],
        out: &mut Vec<Detection>,
        observe: Option<&mut dyn FnMut(&Chip)>,
        mut residual: Option<(&mut Vec<f32>, usize)>,
    ) {
        let first_new = out.len();
        let Self { ring, stages, sample_rate_hz, rate, flicker, residual_next, residual_cursors, .. } = self;
        // A shorter-lived trait object for the context, as a plain `&mut dyn` argument would reborrow.
        let observe = observe.map(|o| o as &mut dyn FnMut(&Chip));
        let mut context = Context { fs: *sample_rate_hz, out, rate, flicker, observe };
        for piece in samples.chunks(PIECE) {
            ring.append(piece, |window| {
                advance(stages, 0, window, window.written() as f64, &mut context);
                if let Some((residual, below)) = residual.as_mut() {
                    let uppers = &stages[..(*below).min(stages.len())];
                    // As far as every stage has read and every replica being laid reaches (its smoothed clock
                    // may end a fraction of a sample short of the chip its stage read; one that cancels
                    // nothing lays no entries, and the last stage's is never laid).
                    let reach = |s: &Stage| match s.replica.is_active() {
                        true => s.clock.next_start().min(s.replica.end()),
                        false => s.clock.next_start(),
                    };
                    let read = uppers.iter().filter(|s| s.running).map(reach).fold(window.written() as f64, f64::min);
                    let to = (read as u64).max(*residual_next);
                    let cursors = &mut residual_cursors[..uppers.len()];
                    residual_samples(window, uppers, cursors, *residual_next, to, residual);
                    *residual_next = to;
                }
            });
        }
        // Each stage reports in time order; stages lag one another by a chip or two.
        out[first_new..].sort_unstable_by(|a, b| a.t_s.total_cmp(&b.t_s));
    }
}

/// What every stage reports into.
struct Context<'a> {
    fs: f64,
    out: &'a mut Vec<Detection>,
    rate: &'a mut RateMeter,
    /// The first stage's flicker fit, which the stages below take out of their chips too.
    flicker: &'a mut FlickerCanceller,
    /// Takes every chip the first stage reads, if given.
    observe: Option<&'a mut dyn FnMut(&Chip)>,
}

/// Runs stage `i` and the stages below it as far as `limit` (the newest sample, or where the stage above
/// has read to). A stage that starts or stops cancelling, goes to sleep or wakes the one below stops there;
/// the stages below catch up to that chip before they start, stop or wake, so every stage sees the same
/// replicas at the same samples whatever the chunking.
fn advance(stages: &mut [Stage], i: usize, window: &Window<'_>, limit: f64, context: &mut Context<'_>) {
    loop {
        let (uppers, rest) = stages.split_at_mut(i);
        let Some((stage, lower)) = rest.split_first_mut() else { return };
        let change = run(stage, (i, lower.is_empty()), uppers, lower, window, limit, context);
        let position = stage.clock.next_start().min(stage.replica.end());
        let lower_running = lower.first().is_some_and(|s| s.running);
        if lower_running {
            advance(stages, i + 1, window, position, context);
        }
        match change {
            None => return,
            Some(Change::CatchUp) => {}
            Some(change @ (Change::Locked | Change::Wake)) => {
                let (uppers, rest) = stages.split_at_mut(i + 1);
                if let Some(next) = rest.first_mut() {
                    if change == Change::Locked {
                        next.begin(uppers, window, position, context.fs);
                    } else {
                        next.wake(uppers, window, position);
                    }
                }
            }
            Some(Change::Unlocked) => stages[i + 1..].iter_mut().for_each(Stage::stop),
            Some(Change::Sleep) => {
                // Searching, it cancels nothing: no stage below runs.
                let floor = i.checked_sub(1).and_then(|above| stages[above].replica.residual_power());
                let stage = &mut stages[i];
                stage.stop();
                // The stage above, ahead by at most a piece and a few chips, must not have passed the wake:
                // then it wakes the stage at the same chip however the samples came.
                let sleep = (SLEEP_FRAMES * FRAME as f64 * stage.clock.nominal())
                    .max(2.0 * (PIECE as f64 + 8.0 * stage.clock.reach()));
                stage.asleep = Some(Asleep { until: stage.clock.next_start() + sleep, floor });
                return;
            }
        }
    }
}

/// Reads stage `i`'s chips up to `limit`, stopping early at a chip that starts or stops its cancelling, that
/// ends its listening or the sleep of the stage below (on its timer, or at a frame read that finds its
/// residual grown, [`WAKE_RISE`]), or before a frame's reading that the stages below (`lower`) must first
/// catch up to.
/// The last stage (`last`) has no stage below to read its replica, and keeps none, unless it is the first:
/// the first stage's replica also tells the flicker fit which part of each chip is the beacon's own.
fn run(
    stage: &mut Stage,
    (i, last): (usize, bool),
    uppers: &[Stage],
    lower: &[Stage],
    window: &Window<'_>,
    limit: f64,
    context: &mut Context<'_>,
) -> Option<Change> {
    let (taken, held, inverted) = held_above(uppers);
    let taken = &taken[..held];
    let keeps_replica = !last || i == 0;
    let below_cancels = lower.iter().any(|s| s.running && s.replica.is_active());
    let below_running = lower.first().is_some_and(|s| s.running);
    let asleep_below = lower.first().and_then(|s| s.asleep);
    let wakes_below = asleep_below.map_or(f64::INFINITY, |a| a.until);
    let wake_floor = asleep_below.and_then(|a| a.floor);
    let Stage { clock, chips, state, replica, replica_cursors, search, pending, cleaned, lower_cursors, .. } = stage;
    let mut signal = Residual { plain: Plain { window }, uppers, cursors: &mut replica_cursors[..uppers.len()], limit };
    let mut resumed = std::mem::take(pending);
    let mut quiet = quiet_until(state);
    loop {
        let chip = if std::mem::take(&mut resumed) {
            *chips.get(chips.count() - 1)
        } else {
            let Some(chip) = clock.next_chip(&mut signal) else { break };
            let chip = Chip { value: less_flicker(i, &chip, replica, context.flicker), ..chip };
            chips.push(chip);
            if let (0, Some(observe)) = (i, context.observe.as_mut()) {
                observe(chips.get(chips.count() - 1));
            }
            // The stage below catches up before a frame is read whether it cancels yet or not: it may lock
            // on the way, and the frame is then read less its beacon however the samples were chunked.
            if chips.count() >= quiet && below_running && reads_a_frame(state, chips.count()) {
                *pending = true;
                return Some(Change::CatchUp);
            }
            chip
        };
        let count = chips.count();
        // Locked between frames, a chip reads no frame and changes no cancelling: it only lays the replica
        // (and may wake the stage below).
        let mut change = None;
        if count >= quiet {
            let before = state.lock();
            // The frame whose reading this chip completes, unless the state waits for a later one.
            let j = count.wrapping_sub(FRAME + TRAIL + READ_DELAY);
            if count >= LEAD + FRAME + TRAIL + READ_DELAY
                && !waits(state, j)
                && !strides_past(state, !taken.is_empty(), chips, j, search.vain_since, context.fs)
            {
                let cleaning = below_cancels && reads_a_frame(state, count);
                if cleaning {
                    less_replicas(chips, cleaned, lower, lower_cursors, j);
                }
                let frame_chips: &ChipRing = if cleaning { cleaned } else { chips };
                let reader =
                    Reader { chips: frame_chips, fs: context.fs, taken, inverted, search: *search, below_cancels };
                step(state, &reader, j, clock, context);
                quiet = quiet_until(state);
            }
            let read = if below_cancels { &*cleaned } else { &*chips };
            let Cancelling { change: changed, refit } =
                cancelling_change(before, state, replica, (chips, read, j), keeps_replica);
            change = changed;
            if refit && risen_over(wake_floor, replica) {
                change = Some(Change::Wake);
            }
            if change == Some(Change::Unlocked) {
                *search = SearchTimes::starting(chip.start + chip.period, context.fs);
            }
        }
        if keeps_replica {
            replica.push(&chip);
        }
        if change.is_some() {
            return change;
        }
        let end = chip.start + chip.period;
        if end >= wakes_below {
            return Some(Change::Wake);
        }
        if i > 0 && end >= search.listen_until && *state == State::Search {
            return Some(Change::Sleep);
        }
    }
    None
}

/// The chip count before which a stage in `state` has nothing to do but lay its replica: a locked stage's
/// next frame is read (and the stages below catch up to it) once its last chip and those after it that the
/// reading waits for are in ([`reads_a_frame`], [`waits`]); searching or holding a candidate, every chip is
/// looked at.
fn quiet_until(state: &State) -> u64 {
    match *state {
        State::Locked { next, .. } => next + FRAME + TRAIL + READ_DELAY,
        _ => 0,
    }
}

/// The IDs the stages above are locked on (the first `held`), and whether the first stage's reads inverted.
fn held_above(uppers: &[Stage]) -> ([u16; MAX_STAGES], usize, Option<bool>) {
    let mut taken = [0u16; MAX_STAGES];
    let mut held = 0;
    for id in uppers.iter().filter_map(|u| u.state.locked_id()) {
        taken[held] = id;
        held += 1;
    }
    let polarity = uppers.first().and_then(|u| match u.state {
        State::Locked { inverted, .. } => Some(inverted),
        _ => None,
    });
    (taken, held, polarity)
}

/// Whether [`step`] has nothing to do with the frame at chip `j` in `state`: locked or holding a candidate,
/// before the next frame is due (and, a candidate, not at a rival's place a bit or two on).
fn waits(state: &State, j: u64) -> bool {
    match *state {
        State::Search => false,
        State::Locked { next, .. } => j < next,
        State::Candidate { next, at, .. } => j < next && j != at + 2 && j != at + 4,
    }
}

/// Stage `i`'s `chip` less the mains flicker. The first stage fits the flicker: locked, leaving out its
/// beacon's own part of the chip (its `replica`'s: the frame repeats, and its spectral lines may sit near a
/// mains harmonic). The flicker is the same in the residual, so a stage below takes out the first stage's fit
/// at its own chip's time; a fit of its own would find the lines of what the cancelling leaves at the frame
/// rate's multiples.
#[inline]
fn less_flicker(i: usize, chip: &Chip, replica: &Replica, flicker: &mut FlickerCanceller) -> f64 {
    if i == 0 {
        let own = replica.predict();
        flicker.process_aided(chip.value, chip.period, |cleaned| (cleaned, own))
    } else {
        chip.value - flicker.fitted_at(chip.start + 0.5 * chip.period)
    }
}

/// What the step from a lock of `before` (its ID and next frame's start, [`State::lock`]) to `state` changed
/// in a stage's cancelling, and whether it read a frame while locked (and so refit the replica, if the stage
/// keeps one): a lock starts the replica (if the stage keeps one), fitted on the two frames that made it; a
/// frame read while locked (at `j`, of `read`, the stage's `chips` less the stages below) refits it; an
/// unlock stops it.
fn cancelling_change(
    before: Option<(u16, u64)>,
    state: &State,
    replica: &mut Replica,
    (chips, read, j): (&ChipRing, &ChipRing, u64),
    keeps_replica: bool,
) -> Cancelling {
    let (change, refit) = match (before, state.lock()) {
        (None, Some((id, next))) => {
            if keeps_replica {
                replica.start(id, next, chips, next.saturating_sub(2 * FRAME + LEAD));
            }
            (Some(Change::Locked), false)
        }
        (Some(_), None) => {
            replica.stop();
            (Some(Change::Unlocked), false)
        }
        (Some((_, was)), Some((_, next))) if was != next => {
            replica.refit(read, j + FRAME);
            (None, true)
        }
        _ => (None, false),
    };
    Cancelling { change, refit }
}

/// What [`cancelling_change`] did.
struct Cancelling {
    /// The lock started (and the replica with it, if the stage keeps one) or ended (and the replica stopped).
    change: Option<Change>,
    /// A frame was read while locked, and the replica (if the stage keeps one) refit on it.
    refit: bool,
}

/// Whether the replica just refit leaves a residual power risen [`WAKE_RISE`] times over `floor`, that of
/// the sleeping stage below.
fn risen_over(floor: Option<f64>, replica: &Replica) -> bool {
    let Some(floor) = floor else { return false };
    // (A floor of nothing, from a capture of digital silence under the beacon, would wake it at every frame.)
    replica.residual_power().is_some_and(|p| p > WAKE_RISE * floor.max(1e-30))
}

/// Whether a stage below the first (`below_first`), searching, passes over the frame at `j`: once it has
/// searched in vain for [`FULL_SEARCH_S`] since `vain_since` it looks at one chip in [`SEARCH_STRIDE_BELOW`]
/// (a beacon's frames start 54 chips apart, and 54 and the stride share no factor, so one of its next few
/// frames starts on a chip looked at).
fn strides_past(state: &State, below_first: bool, chips: &ChipRing, j: u64, vain_since: f64, fs: f64) -> bool {
    *state == State::Search
        && below_first
        && j % SEARCH_STRIDE_BELOW != 0
        && chips.get(j - LEAD).start - vain_since > FULL_SEARCH_S * fs
}

/// Whether the chip that made `count` completes the reading of a frame in `state` (while locked, or
/// confirming a new beacon); a search reads at every chip, while no stage below runs.
fn reads_a_frame(state: &State, count: u64) -> bool {
    let Some(j) = count.checked_sub(LEAD + FRAME + TRAIL + READ_DELAY).map(|k| k + LEAD) else { return false };
    match *state {
        State::Search => false,
        State::Candidate { next, .. } | State::Locked { next, .. } => j >= next,
    }
}

/// Fills `cleaned` with the chips of the frame at `j` (and those its reading uses around it), each less the
/// mean over its interval of every replica the stages below cancel.
fn less_replicas(
    chips: &ChipRing,
    cleaned: &mut ChipRing,
    lower: &[Stage],
    cursors: &mut [Cursor; MAX_STAGES],
    j: u64,
) {
    // Chips tile: each replica's integral at a chip's end is the one at the next chip's start.
    let mut last_end = [(f64::NAN, 0.0); MAX_STAGES];
    for k in j - LEAD..j + FRAME + TRAIL {
        let c = *chips.get(k);
        let end = c.start + c.period;
        let mut below = 0.0;
        let active = lower.iter().zip(cursors.iter_mut()).filter(|(s, _)| s.running && s.replica.is_active());
        for ((s, cursor), last) in active.zip(&mut last_end) {
            let at_end = s.replica.integral(cursor, end);
            let at_start = if last.0 == c.start { last.1 } else { s.replica.integral(cursor, c.start) };
            below += at_end - at_start;
            *last = (end, at_end);
        }
        cleaned.set(k, Chip { value: c.value - below / c.period, ..c });
    }
}

/// A stage's view for reading frames: its chips, and what the stages above hold.
struct Reader<'a> {
    chips: &'a ChipRing,
    fs: f64,
    /// The IDs the stages above are locked on: found here they are what is left of their cancelling.
    taken: &'a [u16],
    /// Whether the first stage's beacon reads inverted: every beacon on one photodiode and amplifier reads
    /// with the same polarity, so a frame below that reads the other way is what a cancelling left.
    inverted: Option<bool>,
    /// Where the stage's search stands.
    search: SearchTimes,
    /// Whether a stage below cancels a beacon: a trial lock then waits for its replica to settle.
    below_cancels: bool,
}

fn detection(reader: &Reader<'_>, j: u64, id: u16, read: &FrameRead, crc_ok: bool) -> Detection {
    let Reader { chips, fs, taken, .. } = *reader;
    let start: &Chip = chips.get(j);
    let end = chips.get(j + FRAME - 1);
    let period = (end.start + end.period - start.start) / FRAME as f64;
    Detection {
        t_s: start.start / fs,
        id: BeaconId::Manchester(id),
        crc_ok,
        amplitude: read.amplitude,
        confidence: if crc_ok { read.confidence } else { 0.0 },
        chip_rate_hz: fs / period,
        // Every stage above is locked, cancelling its beacon, while this one reads.
        under: u8::try_from(taken.len()).unwrap_or(u8::MAX),
    }
}

/// Whether `rival`, a reading a bit or two away from a first frame's `first`, passes its CRC with another ID
/// (one a stage above holds included) and reads more clearly: then `first` is likely that frame read off its
/// place. A beacon repeats one frame, so such a misreading repeats too, and so does what cancelling a beacon
/// leaves of it at first (measured: the residual of 0x229b read 2 bits late as 0x8a6d, confirmed two
/// frames on once a confirmation could wait).
fn is_clearer_rival(rival: &FrameRead, first: &FrameRead) -> bool {
    rival.id.is_some() && rival.id != first.id && rival.snr() > ACQUIRE_MIN_SNR && rival.weakest > first.weakest
}

/// Whether a reading a bit or two before the first frame at `j` is a clearer rival of it (the search has
/// passed those places; the ones after are looked at as their chips come in).
fn clearer_rival_before(chips: &ChipRing, j: u64, first: &FrameRead) -> bool {
    [2, 4]
        .into_iter()
        .filter(|&d| j >= LEAD + d)
        .any(|d| read_valid_frame(chips, j - d).is_some_and(|rival| is_clearer_rival(&rival, first)))
}

/// Whether a first frame of a new ID, or the next that confirms it, may be taken: every bit clearly
/// Manchester. A beacon repeats one frame, so a reading a chip off repeats the same wrong word, which passes
/// the CRC once in 256 beacons; and two beacons summed can read as a third (measured: a beacon 5 dB under
/// another made one whose confirming frame's weakest bit was 0.21; one on a clock 116 ppm from the other's,
/// a phantom that held for the whole capture, its first frame's confidence 0.61).
fn acceptable_first(read: &FrameRead) -> bool {
    !read.raw && read.sync.abs() > ACQUIRE_MIN_SYNC && read.snr() > ACQUIRE_MIN_SNR && read.weakest > ACQUIRE_MIN_BIT
}

/// Whether a first frame, or the next that confirms it, may begin a trial lock: a beacon a few dB over
/// another on its own clock reads with some bits and sync chips weakened by the other's chips, and so does
/// a phantom that the two make. A trial cancels the beacon, so that the stages below find the other, and
/// the beacon is reported only once one of its frames, less the others, reads clearly.
fn acceptable_trial(read: &FrameRead) -> bool {
    read.sync.abs() > TRIAL_MIN_SYNC && read.snr() > TRIAL_MIN_SNR && (read.raw || read.weakest > TRIAL_MIN_BIT)
}

impl Reader<'_> {
    /// The ID of `read` if it may begin a beacon here: clear, not one a stage above holds, and (below the
    /// first stage) with the first stage's polarity.
    fn new_id(&self, read: &FrameRead) -> Option<u16> {
        self.allowed_id(read).filter(|_| acceptable_first(read))
    }

    /// The ID of `read` if it may begin a trial lock here.
    fn trial_id(&self, read: &FrameRead) -> Option<u16> {
        self.allowed_id(read).filter(|_| acceptable_trial(read))
    }

    fn allowed_id(&self, read: &FrameRead) -> Option<u16> {
        let polarity_ok = self.inverted.is_none_or(|inverted| (read.sync < 0.0) == inverted);
        read.id.filter(|id| !self.taken.contains(id) && polarity_ok)
    }
}

/// Searching: a first frame at `j`, if one reads there.
fn search(state: &mut State, reader: &Reader<'_>, j: u64) {
    let Reader { chips, fs, taken, search, .. } = *reader;
    if chips.get(j - LEAD).start < search.from
        || strides_past(&State::Search, !taken.is_empty(), chips, j, search.vain_since, fs)
    {
        return;
    }
    // Cheap gate first: the six sync chips, less their baseline, must show a run of three and three: every
    // one of the first three above every one of the last three (or, inverted, below).
    let z = sync_chips(chips, j);
    let (lo_first, hi_first) = (z[0].min(z[1]).min(z[2]), z[0].max(z[1]).max(z[2]));
    let (lo_last, hi_last) = (z[3].min(z[4]).min(z[5]), z[3].max(z[4]).max(z[5]));
    if lo_first <= hi_last && hi_first >= lo_last {
        return;
    }
    let Some(read) = read_raw_trial_frame(chips, j) else { return };
    if let Some(id) = reader.trial_id(&read).filter(|_| !clearer_rival_before(chips, j, &read)) {
        let first = detection(reader, j, id, &read, true);
        let clear = acceptable_first(&read);
        *state = State::Candidate { next: j + FRAME, at: j, id, first, waited: 0, clear };
    }
}

fn step(state: &mut State, reader: &Reader<'_>, j: u64, clock: &mut ChipClock, context: &mut Context<'_>) {
    let chips = reader.chips;
    match *state {
        State::Search => search(state, reader, j),
        State::Candidate { next, at, id, first, waited, clear } => {
            if j == at + 2 || j == at + 4 {
                // The rivals a bit or two later, once their chips are in (see `is_clearer_rival`), against the
                // first frame as it was read (from its plain bits, if so).
                let first = read_trial_frame(chips, at);
                if read_valid_frame(chips, j).is_some_and(|rival| is_clearer_rival(&rival, &first)) {
                    *state = State::Search;
                    step(state, reader, j, clock, context);
                }
                return;
            }
            if j < next {
                return;
            }
            let read = read_trial_frame(chips, j);
            if read.id == Some(id) && acceptable_trial(&read) {
                let proven = clear && acceptable_first(&read);
                if proven {
                    report(first, context);
                    report(detection(reader, j, id, &read, true), context);
                }
                clock.set_gains(TRACK);
                // On trial, this frame, if clear, is the first of two in a row; a clear first frame may still
                // be confirmed as it would have been.
                let trial = (!proven).then(|| Trial {
                    left: TRIAL_FRAMES,
                    clear: acceptable_first(&read).then(|| detection(reader, j, id, &read, true)),
                    first: clear.then_some((first, at + u64::from(CONFIRM_WITHIN_FRAMES) * FRAME)),
                });
                let inverted = read.sync < 0.0;
                let amplitude = read.amplitude;
                *state = State::Locked { next: j + FRAME, id, amplitude, misses: 0, inverted, trial };
                return;
            }
            // A clear candidate gives way only to a clear frame of another beacon.
            let rival = if clear { reader.new_id(&read) } else { reader.trial_id(&read) };
            if rival.is_none() && u32::from(waited) + 1 < CONFIRM_WITHIN_FRAMES {
                // Another beacon a few dB away spoils most frames: the next that reads may confirm.
                *state = State::Candidate { next: j + FRAME, at, id, first, waited: waited + 1, clear };
            } else {
                *state = State::Search;
                step(state, reader, j, clock, context);
            }
        }
        State::Locked { .. } => step_locked(state, reader, j, clock, context),
    }
}

/// Locked (or on trial): the frame at `j`, if it is the next.
fn step_locked(state: &mut State, reader: &Reader<'_>, j: u64, clock: &mut ChipClock, context: &mut Context<'_>) {
    let State::Locked { next, id, amplitude, misses, inverted, trial } = *state else { return };
    if j < next {
        return;
    }
    let read = if trial.is_some() { read_trial_frame(reader.chips, j) } else { read_frame(reader.chips, j) };
    let next = j + FRAME;
    if read.id == Some(id) {
        let amplitude = amplitude + 0.1 * (read.amplitude - amplitude);
        let this = detection(reader, j, id, &read, true);
        let trial = match trial {
            None => None,
            // On trial, the beacon is proven by two frames in a row that read clearly, or by a clear first
            // frame and a clear one within CONFIRM_WITHIN_FRAMES of it.
            Some(Trial { clear: Some(before), .. }) if acceptable_first(&read) => {
                report(before, context);
                None
            }
            Some(Trial { first: Some((before, by)), .. }) if j <= by && acceptable_first(&read) => {
                report(before, context);
                None
            }
            Some(Trial { left, first, .. }) if left > 1 => {
                Some(Trial { left: left - 1, clear: acceptable_first(&read).then_some(this), first })
            }
            Some(_) => {
                clock.set_gains(ACQUIRE);
                *state = State::Search;
                return;
            }
        };
        if trial.is_none() {
            report(this, context);
        }
        *state = State::Locked { next, id, amplitude, misses: 0, inverted, trial };
        return;
    }
    if let Some(new_id) = reader.new_id(&read) {
        // Another beacon, or a misread that passed the CRC: like any first frame, it counts only once
        // the next frame confirms it.
        let first = detection(reader, j, new_id, &read, true);
        clock.set_gains(ACQUIRE);
        *state = State::Candidate { next, at: j, id: new_id, first, waited: 0, clear: true };
        return;
    }
    if let Some(Trial { left, first, .. }) = trial {
        // On trial, nothing is reported, and the trial ends within TRIAL_FRAMES: sooner on misses, unless a
        // stage below has found a beacon under this one, whose fresh replica may still spoil this one's frames.
        *state = if left > 1 && (misses + 1 < MAX_MISSES || reader.below_cancels) {
            let trial = Some(Trial { left: left - 1, clear: None, first });
            State::Locked { next, id, amplitude, misses: misses + 1, inverted, trial }
        } else {
            clock.set_gains(ACQUIRE);
            State::Search
        };
        return;
    }
    if read.is_present(amplitude) {
        context.out.push(detection(reader, j, id, &read, false));
    }
    if misses + 1 >= MAX_MISSES {
        clock.set_gains(ACQUIRE);
        *state = State::Search;
    } else {
        *state = State::Locked { next, id, amplitude, misses: misses + 1, inverted, trial: None };
    }
}

/// Reports a frame that passed its CRC.
fn report(d: Detection, context: &mut Context<'_>) {
    context.rate.add(&d);
    context.out.push(d);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q_function_matches_known_values() {
        for (x, q) in [(0.0, 0.5), (1.0, 0.158_655_25), (2.0, 0.022_750_13), (3.0, 0.001_349_898)] {
            assert!((q_function(x) - q).abs() < 2e-7, "Q({x})");
        }
    }
}
