//! lumisurvey-core: the signal processing, models and file formats of lumisurvey. No GUI, no audio device:
//! it takes samples (`&[f32]`) and gray images and returns plain data.
//!
//! - [`frame`]: the beacon frame format of `FRAME.md` (Manchester, sync, CRC-8, NRZ patterns, tones).
//! - [`sim`]: the physical simulator, deterministic from a seed: beacons, optics, sound card, noise.
//! - [`audio`]: WAV files, the paper's decoder and the production streaming decoder.
//! - [`camera`]: rolling-shutter photos: the paper's Table I decoder and the production one, photo files,
//!   camera profiles.
//! - [`ber`]: frame error rates against signal strength, and the genie-aided bound.
//! - [`gp`]: Gaussian-process regression of a lamp's light field (exact inference, marginal-likelihood fit).
//! - [`survey`]: the fingerprint map: types, RON files, validation, CSV, merge.
//! - [`localize`]: nearest-match localization (kNN, weighted kNN) over an inverted index.
//!   [`localize::track`] follows a receiver through a recording.
//! - [`parallel`]: work spread over the cores, results in order.
//! - [`text`]: numbers and file bytes made safe for a one-line message.

pub mod audio;
pub mod ber;
pub mod camera;
pub mod frame;
pub mod gp;
pub mod localize;
pub mod parallel;
pub mod sim;
pub mod survey;
pub mod text;
