//! WAV files: RIFF/WAVE with PCM integer samples of 8, 16, 24 or 32 bits, or IEEE float of 32 bits, any
//! number of channels (`WAVE_FORMAT_EXTENSIBLE` too). Reading checks every length against the file, so a
//! broken file is an error that names the problem, never a panic. Samples come out as `f32` in full-scale
//! units (`[-1, 1)`).

use std::io::Write;
use std::path::Path;

use crate::text::escape_bytes;

/// Errors reading or writing a WAV file.
#[derive(Debug, thiserror::Error)]
pub enum WavError {
    #[error("cannot read ({cause}): {path}")]
    Read { path: String, cause: std::io::Error },
    #[error("cannot write ({cause}): {path}")]
    Write { path: String, cause: std::io::Error },
    #[error("not a WAV file: {0}")]
    NotWav(&'static str),
    #[error("truncated WAV file: {0}")]
    Truncated(String),
    #[error("unsupported WAV format: {0}")]
    Unsupported(String),
    #[error("the WAV file holds no samples")]
    Empty,
    #[error("channel {channel} asked for, but the file has {channels} channel(s) (channels count from 0)")]
    NoSuchChannel { channel: usize, channels: usize },
    #[error(
        "the file holds {frames} samples a channel; at most {MAX_WHOLE_FRAMES} (1 GiB of samples) are read at once"
    )]
    TooLong { frames: u64 },
    #[error("sample {index} of channel {channel} is not a finite number ({value})")]
    NonFinite { index: usize, channel: usize, value: f32 },
}

/// How the samples of a WAV file are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleFormat {
    Int(u16),
    Float32,
}

impl std::fmt::Display for SampleFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Int(bits) => write!(f, "{bits}-bit integer"),
            Self::Float32 => f.write_str("32-bit float"),
        }
    }
}

/// What a WAV file's header says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WavInfo {
    pub sample_rate_hz: u32,
    pub channels: usize,
    /// The channel being read.
    pub channel: usize,
    pub format: SampleFormat,
    /// Sample frames (one sample of every channel) in the file.
    pub frames: u64,
}

/// One channel of a WAV file, and what the file held.
#[derive(Debug, Clone, PartialEq)]
pub struct WavAudio {
    pub sample_rate_hz: u32,
    pub channels: usize,
    /// The channel these samples came from.
    pub channel: usize,
    pub format: SampleFormat,
    pub samples: Vec<f32>,
}

/// Reads one channel of the WAV file at `path`, whole.
pub fn read_wav(path: &Path, channel: usize) -> Result<WavAudio, WavError> {
    WavReader::open(path, channel)?.read_all()
}

/// Parses a WAV file held in memory and returns channel `channel`.
pub fn parse_wav(bytes: &[u8], channel: usize) -> Result<WavAudio, WavError> {
    WavReader::new(std::io::Cursor::new(bytes), channel, "<memory>")?.read_all()
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

#[derive(Debug, Clone, Copy)]
struct Fmt {
    format: SampleFormat,
    channels: usize,
    sample_rate_hz: u32,
    block_align: usize,
}

fn parse_fmt(body: &[u8]) -> Result<Fmt, WavError> {
    if body.len() < 16 {
        return Err(WavError::NotWav("its fmt chunk is shorter than 16 bytes"));
    }
    let mut tag = u16_at(body, 0);
    let channels = usize::from(u16_at(body, 2));
    let sample_rate_hz = u32_at(body, 4);
    let block_align = usize::from(u16_at(body, 12));
    let bits = u16_at(body, 14);
    if tag == 0xfffe {
        if body.len() < 26 {
            return Err(WavError::NotWav("its extensible fmt chunk is shorter than 26 bytes"));
        }
        tag = u16_at(body, 24); // the first two bytes of the sub-format GUID
    }
    let format = match (tag, bits) {
        (1, 8 | 16 | 24 | 32) => SampleFormat::Int(bits),
        (3, 32) => SampleFormat::Float32,
        (1 | 3, _) => return Err(WavError::Unsupported(format!("{bits} bits a sample (format tag {tag})"))),
        _ => return Err(WavError::Unsupported(format!("format tag {tag} (only PCM 1 and IEEE float 3)"))),
    };
    if channels == 0 {
        return Err(WavError::Unsupported("zero channels".into()));
    }
    if sample_rate_hz == 0 {
        return Err(WavError::Unsupported("a sample rate of 0 Hz".into()));
    }
    let bytes_per_sample = usize::from(bits / 8);
    if block_align != channels * bytes_per_sample {
        return Err(WavError::Unsupported(format!(
            "block align {block_align} for {channels} channel(s) of {bits} bits"
        )));
    }
    Ok(Fmt { format, channels, sample_rate_hz, block_align })
}

/// Sample frames read at a time by [`WavReader::read_all`].
const READ_FRAMES: usize = 1 << 16;
/// The most samples [`WavReader::read_all`] reads: 1 GiB of `f32`, an hour and a half at 48 kHz.
pub const MAX_WHOLE_FRAMES: u64 = 1 << 28;
/// The most bytes [`WavReader::read_into`] reads at once.
const READ_BYTES: usize = 1 << 22;

/// A WAV file read a block at a time: the header is checked against the file's length when it opens, so a
/// truncated file fails before any sample is decoded, and memory stays small however long the file.
#[derive(Debug)]
pub struct WavReader<R> {
    source: R,
    name: String,
    fmt: Fmt,
    info: WavInfo,
    /// Sample frames not yet read.
    remaining: u64,
    bytes: Vec<u8>,
}

impl WavReader<std::io::BufReader<std::fs::File>> {
    /// Opens the WAV file at `path` to read channel `channel`.
    pub fn open(path: &Path, channel: usize) -> Result<Self, WavError> {
        let read_err = |cause| WavError::Read { path: path.display().to_string(), cause };
        let file = std::fs::File::open(path).map_err(read_err)?;
        Self::new(std::io::BufReader::with_capacity(1 << 16, file), channel, &path.display().to_string())
    }
}

impl<R: std::io::Read + std::io::Seek> WavReader<R> {
    /// Reads the header of the WAV file in `source` (named `name` in errors) to read channel `channel`.
    pub fn new(mut source: R, channel: usize, name: &str) -> Result<Self, WavError> {
        let io = |cause| WavError::Read { path: name.to_owned(), cause };
        let file_len = source.seek(std::io::SeekFrom::End(0)).map_err(io)?;
        source.seek(std::io::SeekFrom::Start(0)).map_err(io)?;
        let mut riff = [0u8; 12];
        if file_len < 12 || source.read_exact(&mut riff).is_err() {
            return Err(WavError::NotWav("it is shorter than a RIFF header"));
        }
        match &riff[0..4] {
            b"RIFF" => {}
            b"RF64" | b"BW64" => {
                return Err(WavError::Unsupported(format!(
                    "{} (64-bit WAV): save it as a plain WAV of at most 4 GB",
                    escape_bytes(&riff[0..4])
                )));
            }
            b"RIFX" => return Err(WavError::Unsupported("RIFX (big-endian WAV)".into())),
            _ => return Err(WavError::NotWav("it does not start with RIFF")),
        }
        if &riff[8..12] != b"WAVE" {
            return Err(WavError::NotWav("its RIFF type is not WAVE"));
        }
        let (mut fmt, mut data) = (None, None);
        let mut at = 12u64;
        while at + 8 <= file_len && (fmt.is_none() || data.is_none()) {
            let mut header = [0u8; 8];
            source.seek(std::io::SeekFrom::Start(at)).map_err(io)?;
            source.read_exact(&mut header).map_err(io)?;
            let declared = u64::from(u32_at(&header, 4));
            let body_start = at + 8;
            let remaining = file_len - body_start;
            let id = &header[0..4];
            if id == b"data" {
                // 0xffffffff is what a recorder writes while it streams: the data runs to the end of the file.
                let len = if declared == u64::from(u32::MAX) { remaining } else { declared };
                if len > remaining {
                    return Err(WavError::Truncated(format!(
                        "the data chunk declares {len} bytes but the file holds {remaining}"
                    )));
                }
                data = Some((body_start, len));
            } else {
                if declared > remaining {
                    return Err(WavError::Truncated(format!(
                        "the \"{}\" chunk declares {declared} bytes but the file holds {remaining}",
                        escape_bytes(id)
                    )));
                }
                if id == b"fmt " {
                    if declared > 1 << 16 {
                        return Err(WavError::NotWav("its fmt chunk is implausibly long"));
                    }
                    let mut body = vec![0u8; declared as usize];
                    source.read_exact(&mut body).map_err(io)?;
                    fmt = Some(parse_fmt(&body)?);
                }
            }
            at = body_start + declared + (declared & 1);
        }
        let fmt = fmt.ok_or(WavError::NotWav("it has no fmt chunk"))?;
        let (data_start, data_len) = data.ok_or_else(|| WavError::Truncated("it has no data chunk".into()))?;
        if channel >= fmt.channels {
            return Err(WavError::NoSuchChannel { channel, channels: fmt.channels });
        }
        if data_len % fmt.block_align as u64 != 0 {
            return Err(WavError::Truncated(format!(
                "the data chunk ends inside a sample frame ({data_len} bytes, frames of {})",
                fmt.block_align
            )));
        }
        let frames = data_len / fmt.block_align as u64;
        if frames == 0 {
            return Err(WavError::Empty);
        }
        source.seek(std::io::SeekFrom::Start(data_start)).map_err(io)?;
        let info =
            WavInfo { sample_rate_hz: fmt.sample_rate_hz, channels: fmt.channels, channel, format: fmt.format, frames };
        Ok(Self { source, name: name.to_owned(), fmt, info, remaining: frames, bytes: Vec::new() })
    }

    pub fn info(&self) -> &WavInfo {
        &self.info
    }

    /// Appends up to `max_frames` samples of the channel to `out`; returns how many (0 at the end).
    pub fn read_into(&mut self, out: &mut Vec<f32>, max_frames: usize) -> Result<usize, WavError> {
        // At most a few megabytes at a time, however wide a frame the header declares.
        let frames = (max_frames as u64).min(self.remaining).min((READ_BYTES / self.fmt.block_align).max(1) as u64);
        let frames = frames as usize;
        if frames == 0 {
            return Ok(0);
        }
        self.bytes.resize(frames * self.fmt.block_align, 0);
        self.source.read_exact(&mut self.bytes).map_err(|cause| WavError::Read { path: self.name.clone(), cause })?;
        let first = out.len();
        convert_channel(&self.bytes, &self.fmt, self.info.channel, out);
        // Only float samples can be other than finite.
        if matches!(self.fmt.format, SampleFormat::Float32)
            && let Some(i) = out[first..].iter().position(|s| !s.is_finite())
        {
            let index = (self.info.frames - self.remaining) as usize + i;
            return Err(WavError::NonFinite { index, channel: self.info.channel, value: out[first + i] });
        }
        self.remaining -= frames as u64;
        Ok(frames)
    }

    /// Reads every remaining sample of the channel: at most [`MAX_WHOLE_FRAMES`] (a longer file is read a block
    /// at a time, with [`Self::read_into`]).
    pub fn read_all(mut self) -> Result<WavAudio, WavError> {
        if self.remaining > MAX_WHOLE_FRAMES {
            return Err(WavError::TooLong { frames: self.remaining });
        }
        let mut samples = Vec::with_capacity(usize::try_from(self.remaining).unwrap_or(0));
        while self.read_into(&mut samples, READ_FRAMES)? > 0 {}
        let WavInfo { sample_rate_hz, channels, channel, format, .. } = self.info;
        Ok(WavAudio { sample_rate_hz, channels, channel, format, samples })
    }
}

/// Appends one channel's samples from whole sample frames in `data`.
fn convert_channel(data: &[u8], fmt: &Fmt, channel: usize, out: &mut Vec<f32>) {
    match fmt.format {
        SampleFormat::Int(8) => gather::<1>(data, fmt, channel, out, |s| (f32::from(s[0]) - 128.0) / 128.0),
        SampleFormat::Int(16) => gather::<2>(data, fmt, channel, out, |s| f32::from(i16::from_le_bytes(s)) / 32_768.0),
        SampleFormat::Int(24) => gather::<3>(data, fmt, channel, out, |s| {
            (i32::from_le_bytes([0, s[0], s[1], s[2]]) >> 8) as f32 / 8_388_608.0
        }),
        SampleFormat::Int(_) => {
            gather::<4>(data, fmt, channel, out, |s| (f64::from(i32::from_le_bytes(s)) / 2_147_483_648.0) as f32);
        }
        SampleFormat::Float32 => gather::<4>(data, fmt, channel, out, f32::from_le_bytes),
    }
}

/// One channel's samples of `W` bytes each, converted by `to_f32`; mono data is read straight through.
fn gather<const W: usize>(data: &[u8], fmt: &Fmt, channel: usize, out: &mut Vec<f32>, to_f32: impl Fn([u8; W]) -> f32) {
    let word = |s: &[u8]| {
        let mut b = [0u8; W];
        b.copy_from_slice(&s[..W]);
        b
    };
    if fmt.channels == 1 {
        out.extend(data.chunks_exact(W).map(|s| to_f32(word(s))));
    } else {
        let offset = channel * W;
        out.extend(data.chunks_exact(fmt.block_align).map(|frame| to_f32(word(&frame[offset..]))));
    }
}

/// Writes mono samples as a WAV file: 16-bit PCM (clipped to full scale), or 32-bit float. The file is
/// written beside its final name and renamed over it, so a failed write leaves no half file.
pub fn write_wav(path: &Path, samples: &[f32], sample_rate_hz: u32, format: SampleFormat) -> Result<(), WavError> {
    let write_err = |cause| WavError::Write { path: path.display().to_string(), cause };
    if path.is_dir() {
        return Err(write_err(std::io::Error::other("it is a folder; name a file in it")));
    }
    let bytes = encode_wav(samples, sample_rate_hz, format)?;
    let tmp = path.with_extension("wav.partial");
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(&bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(write_err)
}

/// A mono WAV file written as the samples come (a recording, or a long simulation): the samples go to
/// `NAME.wav.partial` beside the final name, and [`WavRecorder::finish`] writes the lengths into the header,
/// syncs and renames it into place. A recording dropped unfinished removes its partial file, so no half WAV
/// is ever left under the final name. 16-bit integer (clipped to full scale) or 32-bit float samples.
#[derive(Debug)]
pub struct WavRecorder {
    path: std::path::PathBuf,
    partial: std::path::PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
    sample_rate_hz: u32,
    format: SampleFormat,
    samples: u64,
}

/// The most data bytes one WAV file can hold.
const MAX_WAV_DATA_BYTES: u64 = u32::MAX as u64 - 36;

impl WavRecorder {
    /// A 16-bit recording.
    pub fn create(path: &Path, sample_rate_hz: u32) -> Result<Self, WavError> {
        Self::create_as(path, sample_rate_hz, SampleFormat::Int(16))
    }

    /// A recording of `format`: 16-bit integer or 32-bit float.
    pub fn create_as(path: &Path, sample_rate_hz: u32, format: SampleFormat) -> Result<Self, WavError> {
        let (tag, bits) = match format {
            SampleFormat::Int(16) => (1, 16),
            SampleFormat::Float32 => (3, 32),
            SampleFormat::Int(_) => return Err(WavError::Unsupported(format!("writing {format} samples"))),
        };
        if path.is_dir() {
            return Err(WavError::Write {
                path: path.display().to_string(),
                cause: std::io::Error::other("it is a folder; name a file in it"),
            });
        }
        let partial = path.with_extension("wav.partial");
        let write_err = |cause| WavError::Write { path: partial.display().to_string(), cause };
        let file = std::fs::File::create(&partial).map_err(write_err)?;
        let mut file = std::io::BufWriter::new(file);
        file.write_all(&wav_header(tag, 1, bits, sample_rate_hz, 0)).map_err(write_err)?;
        Ok(Self { path: path.to_owned(), partial, file: Some(file), sample_rate_hz, format, samples: 0 })
    }

    fn bytes_per_sample(&self) -> u64 {
        if self.format == SampleFormat::Float32 { 4 } else { 2 }
    }

    /// Appends samples (16-bit ones clipped to full scale). A file that would pass 4 GiB is an error, and
    /// what was recorded before stays whole for [`Self::finish`].
    pub fn write(&mut self, samples: &[f32]) -> Result<(), WavError> {
        if (self.samples + samples.len() as u64) * self.bytes_per_sample() > MAX_WAV_DATA_BYTES {
            return Err(WavError::Unsupported("a WAV file of more than 4 GiB".into()));
        }
        let float = self.format == SampleFormat::Float32;
        let Some(file) = self.file.as_mut() else { return Ok(()) };
        let write_err = |cause| WavError::Write { path: self.partial.display().to_string(), cause };
        for s in samples {
            if float {
                file.write_all(&s.to_le_bytes()).map_err(write_err)?;
            } else {
                let q = (f64::from(*s) * 32_768.0).round().clamp(-32_768.0, 32_767.0) as i16;
                file.write_all(&q.to_le_bytes()).map_err(write_err)?;
            }
        }
        self.samples += samples.len() as u64;
        Ok(())
    }

    /// Samples recorded so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / f64::from(self.sample_rate_hz)
    }

    /// Completes the file under its final name.
    pub fn finish(mut self) -> Result<std::path::PathBuf, WavError> {
        use std::io::{Seek, SeekFrom};
        let write_err = |cause| WavError::Write { path: self.path.display().to_string(), cause };
        let Some(file) = self.file.take() else { return Ok(self.path.clone()) };
        let (tag, bits) = if self.format == SampleFormat::Float32 { (3, 32) } else { (1, 16) };
        let data_len = (self.samples * self.bytes_per_sample()) as usize;
        let header = wav_header(tag, 1, bits, self.sample_rate_hz, data_len);
        let result = (|| {
            let mut file = file.into_inner().map_err(std::io::IntoInnerError::into_error)?;
            file.seek(SeekFrom::Start(0))?;
            file.write_all(&header)?;
            file.sync_all()?;
            std::fs::rename(&self.partial, &self.path)
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.partial);
        }
        result.map_err(write_err)?;
        Ok(self.path.clone())
    }
}

impl Drop for WavRecorder {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// The 44-byte header of a canonical WAV file: `tag` 1 for PCM integers, 3 for IEEE float; `data_len` bytes
/// of interleaved samples follow it.
pub fn wav_header(tag: u16, channels: u16, bits: u16, sample_rate_hz: u32, data_len: usize) -> Vec<u8> {
    let align = (u32::from(channels) * u32::from(bits) / 8).min(u32::from(u16::MAX)) as u16;
    let mut out = Vec::with_capacity(44 + data_len);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&u32::try_from(36 + data_len).unwrap_or(u32::MAX).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&tag.to_le_bytes());
    out.extend_from_slice(&channels.to_le_bytes());
    out.extend_from_slice(&sample_rate_hz.to_le_bytes());
    out.extend_from_slice(&sample_rate_hz.saturating_mul(u32::from(align)).to_le_bytes());
    out.extend_from_slice(&align.to_le_bytes());
    out.extend_from_slice(&bits.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&u32::try_from(data_len).unwrap_or(u32::MAX).to_le_bytes());
    out
}

/// The bytes of a mono WAV file.
pub fn encode_wav(samples: &[f32], sample_rate_hz: u32, format: SampleFormat) -> Result<Vec<u8>, WavError> {
    let (tag, bits): (u16, u16) = match format {
        SampleFormat::Int(16) => (1, 16),
        SampleFormat::Float32 => (3, 32),
        SampleFormat::Int(bits) => {
            return Err(WavError::Unsupported(format!("writing {bits}-bit integer")));
        }
    };
    let bytes_per_sample = usize::from(bits / 8);
    let data_len = samples.len() * bytes_per_sample;
    if data_len > (u32::MAX - 36) as usize {
        return Err(WavError::Unsupported("more than 4 GiB of samples".into()));
    }
    let mut out = wav_header(tag, 1, bits, sample_rate_hz, data_len);
    match format {
        SampleFormat::Float32 => samples.iter().for_each(|s| out.extend_from_slice(&s.to_le_bytes())),
        _ => samples.iter().for_each(|s| {
            let q = (f64::from(*s) * 32_768.0).round().clamp(-32_768.0, 32_767.0) as i16;
            out.extend_from_slice(&q.to_le_bytes());
        }),
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A WAV header and data for `channels` interleaved channels of raw little-endian samples.
    fn raw_wav(tag: u16, bits: u16, channels: u16, data: &[u8]) -> Vec<u8> {
        let mut out = wav_header(tag, channels, bits, 48_000, data.len());
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn round_trip_16_bit_and_float() {
        let x: Vec<f32> = (0..100).map(|i| ((i as f32) * 0.1).sin() * 0.5).collect();
        let w16 = parse_wav(&encode_wav(&x, 44_100, SampleFormat::Int(16)).unwrap(), 0).unwrap();
        assert_eq!(w16.sample_rate_hz, 44_100);
        assert!(w16.samples.iter().zip(&x).all(|(a, b)| (a - b).abs() <= 1.0 / 32_768.0));
        let wf = parse_wav(&encode_wav(&x, 48_000, SampleFormat::Float32).unwrap(), 0).unwrap();
        assert_eq!(wf.samples, x);
    }

    #[test]
    fn every_integer_width_reads_to_full_scale_units() {
        // Half of full scale negative, in each width.
        let cases: [(u16, Vec<u8>); 4] = [
            (8, vec![64]),
            (16, (-16_384i16).to_le_bytes().to_vec()),
            (24, vec![0x00, 0x00, 0xc0]),
            (32, (-1_073_741_824i32).to_le_bytes().to_vec()),
        ];
        for (bits, data) in cases {
            let w = parse_wav(&raw_wav(1, bits, 1, &data), 0).unwrap();
            assert_eq!(w.format, SampleFormat::Int(bits));
            assert!((w.samples[0] + 0.5).abs() < 1e-6, "{bits} bits: {}", w.samples[0]);
        }
    }

    #[test]
    fn stereo_picks_the_channel() {
        let data: Vec<u8> = [1000i16, -2000, 3000, -4000].iter().flat_map(|s| s.to_le_bytes()).collect();
        let file = raw_wav(1, 16, 2, &data);
        let right = parse_wav(&file, 1).unwrap();
        assert_eq!(right.channels, 2);
        assert_eq!(right.samples, vec![-2000.0 / 32_768.0, -4000.0 / 32_768.0]);
        assert!(matches!(parse_wav(&file, 2), Err(WavError::NoSuchChannel { channel: 2, channels: 2 })));
    }

    #[test]
    fn broken_files_are_named_errors() {
        assert!(matches!(parse_wav(b"hello world, not a wav", 0), Err(WavError::NotWav(_))));
        assert!(matches!(parse_wav(b"", 0), Err(WavError::NotWav(_))));
        let good = raw_wav(1, 16, 1, &[0u8; 200]);
        assert!(matches!(parse_wav(&good[..good.len() - 11], 0), Err(WavError::Truncated(_))));
        assert!(matches!(parse_wav(&good[..30], 0), Err(WavError::NotWav(_) | WavError::Truncated(_))));
        assert!(matches!(parse_wav(&raw_wav(1, 16, 1, &[]), 0), Err(WavError::Empty)));
        assert!(matches!(parse_wav(&raw_wav(1, 12, 1, &[0; 4]), 0), Err(WavError::Unsupported(_))));
        assert!(matches!(parse_wav(&raw_wav(2, 16, 1, &[0; 4]), 0), Err(WavError::Unsupported(_))));
        let nan: Vec<u8> = [0.5f32, f32::NAN].iter().flat_map(|s| s.to_le_bytes()).collect();
        assert!(matches!(parse_wav(&raw_wav(3, 32, 1, &nan), 0), Err(WavError::NonFinite { index: 1, .. })));
        let inf: Vec<u8> = f32::INFINITY.to_le_bytes().to_vec();
        assert!(matches!(parse_wav(&raw_wav(3, 32, 1, &inf), 0), Err(WavError::NonFinite { index: 0, .. })));
    }

    #[test]
    fn hostile_headers_say_what_they_are_in_one_line() {
        let mut rf64 = raw_wav(1, 16, 1, &[0; 4]);
        rf64[0..4].copy_from_slice(b"RF64");
        let e = parse_wav(&rf64, 0).unwrap_err().to_string();
        assert!(e.starts_with("unsupported WAV format: RF64"), "{e}");
        // A chunk whose ID holds a newline and an escape, declaring more than the file holds.
        let mut odd = raw_wav(1, 16, 1, &[0; 4]);
        odd.splice(12..12, *b"\n\x1b[X\xff\xff\xff\x7f");
        let e = parse_wav(&odd, 0).unwrap_err().to_string();
        assert!(!e.contains('\n') && !e.contains('\u{1b}'), "{e:?}");
        assert!(e.contains(r"\n\u{1b}["), "{e}");
        // A frame of 65535 bytes (block align 65535 for 16383 channels of 32 bits) is read a few MB at a time.
        let mut wide = wav_header(1, 1, 32, 48_000, 65_532 * 2);
        wide[22..24].copy_from_slice(&16_383u16.to_le_bytes());
        wide[32..34].copy_from_slice(&65_532u16.to_le_bytes());
        wide.extend(std::iter::repeat_n(0u8, 65_532 * 2));
        let w = parse_wav(&wide, 16_382).unwrap();
        assert_eq!(w.samples, [0.0, 0.0]);
    }

    /// A file longer than memory should hold whole (sparse here: nothing but its header is written) is
    /// refused by `read_all` before anything is allocated, and still streams.
    #[test]
    fn a_file_too_long_to_read_whole_is_refused_and_streams() {
        let frames = MAX_WHOLE_FRAMES + 1;
        let dir = std::env::temp_dir().join(format!("lumisurvey-wav-long-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("long.wav");
        let mut file = std::fs::File::create(&path).unwrap();
        file.write_all(&wav_header(1, 1, 8, 48_000, frames as usize)).unwrap();
        file.set_len(44 + frames).unwrap();
        drop(file);
        let e = read_wav(&path, 0).unwrap_err();
        assert!(matches!(e, WavError::TooLong { frames: f } if f == frames), "{e}");
        let mut reader = WavReader::open(&path, 0).unwrap();
        let mut block = Vec::new();
        assert_eq!(reader.read_into(&mut block, 1000).unwrap(), 1000);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error_or_a_shorter_capture() {
        let x: Vec<f32> = (0..64).map(|i| (i as f32 / 64.0) - 0.5).collect();
        let file = encode_wav(&x, 48_000, SampleFormat::Int(16)).unwrap();
        for len in 0..file.len() {
            assert!(parse_wav(&file[..len], 0).is_err(), "prefix of {len} bytes parsed");
        }
    }

    #[test]
    fn a_recording_reads_back_and_an_abandoned_one_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("lumisurvey-wav-recorder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("rec.wav");
        let samples: Vec<f32> = (0..5000).map(|i| ((i as f32) * 0.01).sin() * 0.5).collect();
        let mut rec = WavRecorder::create(&path, 44_100).unwrap();
        for part in samples.chunks(777) {
            rec.write(part).unwrap();
        }
        assert!(!path.exists(), "nothing under the final name before finish");
        assert_eq!(rec.samples(), 5000);
        rec.finish().unwrap();
        let back = read_wav(&path, 0).unwrap();
        assert_eq!(back.sample_rate_hz, 44_100);
        assert_eq!(back.samples.len(), 5000);
        assert!(back.samples.iter().zip(&samples).all(|(a, b)| (a - b).abs() <= 1.0 / 32_768.0));

        let abandoned = dir.join("gone.wav");
        let mut rec = WavRecorder::create(&abandoned, 48_000).unwrap();
        rec.write(&samples).unwrap();
        drop(rec);
        assert!(!abandoned.exists() && !abandoned.with_extension("wav.partial").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
