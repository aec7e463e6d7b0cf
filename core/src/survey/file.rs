//! Surveys on disk: pretty RON, saved atomically, loaded with a line and column for what is wrong.
//!
//! Save: the RON goes to `NAME.ron.tmp` in the same folder and is synced; the file it replaces is copied to
//! `NAME.ron.bak`; then the temporary file is renamed over `NAME.ron` (a rename within a folder is atomic),
//! and the folder is synced. A failure at any step leaves `NAME.ron` as it was and removes the temporary file.
//! The copy goes to `NAME.ron.bak.tmp`, is synced and renamed, so the `.bak` too is always a whole file. A
//! save killed half-way leaves a `.tmp` beside a whole `NAME.ron`; the next [`load`] removes it once it is a
//! minute old (in the window, the journal still holds the edits that save was writing).
//!
//! Load refuses what it does not understand rather than drop it: an unknown field (a misspelled
//! `fingerprintz:` would otherwise load as an empty list, and the next save make the loss permanent) is an
//! error naming the field and its line. A UTF-8 byte-order mark at the start is skipped.
//!
//! Versions: 1 (the first draft) named a heard beacon's mean `amplitude_dbfs`; 2 names it `mean_dbfs`. A
//! version 1 file loads (the old name is accepted) and saves as version 2; a newer version is refused.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::{Fingerprint, SURVEY_VERSION, Survey, SurveyError};
use crate::text::Escaped;

/// Something a survey can be written to and then made durable: a file, or a test's failing writer.
pub trait SyncWrite: Write {
    fn sync(&mut self) -> std::io::Result<()>;
}

impl SyncWrite for std::fs::File {
    fn sync(&mut self) -> std::io::Result<()> {
        self.sync_all()
    }
}

/// The RON text of a survey: one line a field at the top, one line a floor, beacon, receiver and fingerprint.
pub fn to_ron(survey: &Survey) -> Result<String, SurveyError> {
    let config = ron::ser::PrettyConfig::new().depth_limit(2).struct_names(false);
    let survey = Survey { version: SURVEY_VERSION, ..survey.clone() };
    ron::ser::to_string_pretty(&survey, config)
        .map(|mut s| {
            s.push('\n');
            s
        })
        .map_err(|e| SurveyError::Encode(e.to_string()))
}

/// Saves `survey` at `path` atomically, keeping the file it replaces as `NAME.ron.bak`.
pub fn save(path: &Path, survey: &Survey) -> Result<(), SurveyError> {
    save_with(path, survey, |tmp| std::fs::File::create(tmp))
}

/// As [`save`], with the temporary file opened by `open` (tests pass a writer that fails half-way).
pub fn save_with<W: SyncWrite>(
    path: &Path,
    survey: &Survey,
    open: impl FnOnce(&Path) -> std::io::Result<W>,
) -> Result<(), SurveyError> {
    let text = to_ron(survey)?;
    write_atomically(path, text.as_bytes(), open)
        .map_err(|cause| SurveyError::Save { path: path.display().to_string(), cause })
}

/// Writes `bytes` to `path` as [`save`] does a survey: through a synced `NAME.tmp`, the old file kept as
/// `NAME.bak`, renamed into place; on failure `path` is as it was and the temporary file is gone.
pub(crate) fn write_atomically<W: SyncWrite>(
    path: &Path,
    bytes: &[u8],
    open: impl FnOnce(&Path) -> std::io::Result<W>,
) -> std::io::Result<()> {
    if path.is_dir() {
        return Err(std::io::Error::other("it is a folder; name a file in it"));
    }
    let tmp = sibling(path, "tmp");
    let result = (|| {
        let mut out = open(&tmp)?;
        out.write_all(bytes)?;
        out.flush()?;
        out.sync()?;
        drop(out);
        if path.exists() {
            let bak = sibling(path, "bak");
            let bak_tmp = sibling(path, "bak.tmp");
            std::fs::copy(path, &bak_tmp)?;
            std::fs::File::open(&bak_tmp)?.sync_all()?;
            std::fs::rename(&bak_tmp, &bak)?;
        }
        std::fs::rename(&tmp, path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            // Makes the rename durable where the platform allows opening a folder.
            if let Ok(dir) = std::fs::File::open(dir) {
                let _ = dir.sync_all();
            }
        }
        Ok(())
    })();
    result.inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
        let _ = std::fs::remove_file(sibling(path, "bak.tmp"));
    })
}

/// `NAME.ron` -> `NAME.ron.<suffix>`.
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.file_name().map(std::ffi::OsStr::to_os_string).unwrap_or_default();
    name.push(format!(".{suffix}"));
    path.with_file_name(name)
}

/// Loads the survey at `path`, removing what an interrupted save left beside it.
///
/// A file in the layout [`to_ron`] writes is streamed: its fingerprint lines are read a batch at a time and
/// parsed on every core, so memory holds the survey and one batch, never the whole text (a campus of 10^6
/// fingerprints, 167 MB of RON, loads in about 200 MB). Any other layout is read whole by [`load_str`].
pub fn load(path: &Path) -> Result<Survey, SurveyError> {
    let name = path.display().to_string();
    let read_err = |cause| SurveyError::Read { path: name.clone(), cause };
    // A pipe or a device cannot be read twice: read it whole.
    let regular = std::fs::metadata(path).is_ok_and(|m| m.is_file());
    let streamed = if regular { load_streaming(path, &name)? } else { None };
    let survey = match streamed {
        Some(survey) => survey,
        None => load_str(&std::fs::read_to_string(path).map_err(read_err)?, &name)?,
    };
    // What a killed save left; one younger than a minute may be another program's save in progress.
    for leftover in [sibling(path, "tmp"), sibling(path, "bak.tmp")] {
        let stale = std::fs::metadata(&leftover)
            .and_then(|m| m.modified())
            .is_ok_and(|t| t.elapsed().is_ok_and(|age| age > LEFTOVER_AGE));
        if stale {
            let _ = std::fs::remove_file(leftover);
        }
    }
    Ok(survey)
}

/// Loads a survey from its RON text; `path` names it in errors.
///
/// The version is read first (a newer file may not parse as this version, and should say so rather than
/// fail). A file laid out as [`to_ron`] writes it, one fingerprint a line, has its fingerprints parsed line by
/// line on every core; any other layout (a hand-edited file) goes through the plain RON parser. Both give the
/// same survey and the same line and column for an error.
pub fn load_str(text: &str, path: &str) -> Result<Survey, SurveyError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    check_version(text, path)?;
    let mut survey = match split_fingerprints(text) {
        Some(parts) => {
            let mut survey = parse_rest(parts.head, parts.tail, parts.list_lines, path)?;
            check_parsed_version(&survey, path)?;
            survey.fingerprints = parse_lines(&parts.lines, path)?;
            survey
        }
        None => {
            let survey: Survey = ron::from_str(text).map_err(|e| parse_error(&e, path, 0, 0))?;
            check_parsed_version(&survey, path)?;
            survey
        }
    };
    survey.version = SURVEY_VERSION;
    Ok(survey)
}

/// Refuses a newer version, and a `version` that is no version at all, before the rest is parsed.
fn check_version(text: &str, path: &str) -> Result<(), SurveyError> {
    match declared_version(text) {
        Some(Ok(version)) => supported_version(version, path),
        Some(Err(found)) => Err(SurveyError::Version { path: path.to_owned(), found }),
        None => Ok(()),
    }
}

/// The version as parsed, wherever it stood in the file (the text scan of [`check_version`] reads only the
/// start): a newer survey is never loaded, and so never saved back as this version.
fn check_parsed_version(survey: &Survey, path: &str) -> Result<(), SurveyError> {
    supported_version(survey.version, path)
}

/// Refuses version 0 (there is none) and any version newer than this code reads.
fn supported_version(version: u32, path: &str) -> Result<(), SurveyError> {
    match version {
        0 => Err(SurveyError::Version { path: path.to_owned(), found: "0".into() }),
        v if v > SURVEY_VERSION => {
            Err(SurveyError::NewerVersion { path: path.to_owned(), found: v, supported: SURVEY_VERSION })
        }
        _ => Ok(()),
    }
}

/// How old a `.tmp` beside a survey must be before [`load`] counts it as a killed save's and removes it.
const LEFTOVER_AGE: std::time::Duration = std::time::Duration::from_secs(60);

/// The list's opening and closing lines as [`to_ron`] writes them.
const LIST_OPEN_LINE: &str = "    fingerprints: [";
const LIST_CLOSE_LINE: &str = "    ],";
/// Fingerprint lines parsed at a time by [`load_streaming`] (about 10 MB of text).
const BATCH_LINES: usize = 1 << 16;
/// The most text before the fingerprint list that [`load_streaming`] reads before it gives the file to the
/// plain parser.
const HEAD_LIMIT_BYTES: usize = 1 << 24;

/// Whether `line` is a fingerprint as [`to_ron`] writes it: `        (x_m: ..., heard: [...]),`.
fn is_fingerprint_line(line: &str) -> bool {
    line.starts_with("        (") && line.ends_with("),")
}

/// [`load`] for a file in the written layout, streamed; `None` where the layout differs.
fn load_streaming(path: &Path, name: &str) -> Result<Option<Survey>, SurveyError> {
    use std::io::BufRead;
    let read_err = |cause| SurveyError::Read { path: name.to_owned(), cause };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let file_len = file.metadata().map_or(0, |m| m.len());
    let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
    let mut line_no = 0;
    let mut head = String::new();
    loop {
        let start = head.len();
        if reader.read_line(&mut head).map_err(read_err)? == 0 || head.len() > HEAD_LIMIT_BYTES {
            return Ok(None);
        }
        line_no += 1;
        // As `split_fingerprints` finds it: a whole line, after at least one other.
        if line_no > 1 && head[start..].strip_suffix('\n') == Some(LIST_OPEN_LINE) {
            head.truncate(start);
            break;
        }
    }
    let head = head.strip_prefix('\u{feff}').unwrap_or(&head);
    check_version(head, name)?;
    let open_line = line_no;
    let mut fingerprints = Vec::new();
    let (mut text, mut spans) = (String::new(), Vec::<(usize, std::ops::Range<usize>)>::new());
    // The first bad fingerprint line is kept, not returned at once: as in [`load_str`], an error in the rest
    // of the survey is the one reported, wherever it lies.
    let mut bad_line = None;
    let mut flush = |text: &mut String, spans: &mut Vec<(usize, std::ops::Range<usize>)>| {
        if bad_line.is_none() {
            let lines: Vec<(usize, &str)> = spans.iter().map(|(n, r)| (*n, &text[r.clone()])).collect();
            match parse_lines(&lines, name) {
                Ok(batch) => {
                    if fingerprints.capacity() == 0 && !spans.is_empty() {
                        // Room for the whole list at this first batch's bytes a line, now that they are known
                        // to be fingerprints (growing by doubling would hold the old and the new list at once:
                        // half again the memory, at the worst moment).
                        let per_line = (text.len() / spans.len()).max(64) as u64;
                        fingerprints.reserve((file_len / per_line).min(1 << 24) as usize * 21 / 20 + 16);
                    }
                    fingerprints.extend(batch);
                }
                Err(e) => bad_line = Some(e),
            }
        }
        text.clear();
        spans.clear();
    };
    loop {
        let start = text.len();
        if reader.read_line(&mut text).map_err(read_err)? == 0 {
            return Ok(None); // an unclosed list: the plain parser says where
        }
        line_no += 1;
        let Some(line) = text[start..].strip_suffix('\n') else {
            return Ok(None); // the last line, unterminated: the plain parser reads it
        };
        if line == LIST_CLOSE_LINE {
            text.truncate(start);
            break;
        }
        if line.trim().is_empty() {
            text.truncate(start);
            continue;
        }
        if !is_fingerprint_line(line) {
            return Ok(None);
        }
        spans.push((line_no, start..start + line.len()));
        if spans.len() >= BATCH_LINES {
            flush(&mut text, &mut spans);
        }
    }
    flush(&mut text, &mut spans);
    let mut tail = String::new();
    std::io::Read::read_to_string(&mut reader, &mut tail).map_err(read_err)?;
    let mut survey = parse_rest(head, &tail, (open_line, line_no), name)?;
    check_parsed_version(&survey, name)?;
    if let Some(e) = bad_line {
        return Err(e);
    }
    if fingerprints.capacity() > fingerprints.len() + fingerprints.len() / 10 + 16 {
        fingerprints.shrink_to_fit();
    }
    survey.fingerprints = fingerprints;
    survey.version = SURVEY_VERSION;
    Ok(Some(survey))
}

/// The survey without its fingerprints: `head` (the text before the list's opening line, ending in a line
/// break) and `tail` (after its closing line), with an empty list between. `list_lines` are the opening and
/// closing lines' numbers in the file, so that an error after the list names its line there.
fn parse_rest(head: &str, tail: &str, list_lines: (usize, usize), path: &str) -> Result<Survey, SurveyError> {
    let (open, close) = list_lines;
    let rest = format!("{head}{LIST_OPEN_LINE}],\n{tail}");
    ron::from_str(&rest).map_err(|e| {
        let shift = if e.span.start.line > open { close - open } else { 0 };
        parse_error(&e, path, shift, 0)
    })
}

/// Fingerprint lines (numbered as in the file) parsed on every core: by the fast reader, or by RON where it
/// declines, which then names the line and column of an error.
fn parse_lines(lines: &[(usize, &str)], path: &str) -> Result<Vec<Fingerprint>, SurveyError> {
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get).clamp(1, 8);
    let chunk = lines.len().div_ceil(threads).max(1);
    let parsed: Vec<Result<Vec<Fingerprint>, SurveyError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = lines
            .chunks(chunk)
            .map(|lines| {
                scope.spawn(move || {
                    let mut names = fast::Names::default();
                    lines
                        .iter()
                        .map(|&(n, line)| {
                            let item = &line[8..line.len() - 1];
                            match fast::fingerprint(item, &mut names) {
                                Some(f) => Ok(f),
                                None => ron::from_str::<Fingerprint>(item).map_err(|e| parse_error(&e, path, n - 1, 8)),
                            }
                        })
                        .collect::<Result<Vec<_>, _>>()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    let mut out = Vec::with_capacity(lines.len());
    for part in parsed {
        out.extend(part?);
    }
    Ok(out)
}

fn parse_error(e: &ron::error::SpannedError, path: &str, line_offset: usize, column_offset: usize) -> SurveyError {
    let message = match &e.code {
        ron::Error::ExceededRecursionLimit => "nested too deeply".to_owned(),
        code => Escaped(&code.to_string()).to_string(),
    };
    SurveyError::Parse {
        path: path.to_owned(),
        line: e.span.start.line + line_offset,
        column: e.span.start.col + if e.span.start.line == 1 { column_offset } else { 0 },
        message,
    }
}

/// The `version: N` among the first lines of a survey, if there: the number, or the text where a number
/// does not fit (`-1`, `99999999999`).
fn declared_version(text: &str) -> Option<Result<u32, String>> {
    let mut end = text.len().min(4096);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let head = &text[..end];
    let at = head.find("version:")? + "version:".len();
    let rest = head[at..].trim_start();
    let token: String =
        rest.chars().take(24).take_while(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '+' | '.')).collect();
    if token.is_empty() {
        return None;
    }
    Some(token.parse::<u32>().map_err(|_| token))
}

/// A survey's text cut around its fingerprints: the text before the list's line (ending in its line break),
/// the fingerprint lines (with their line numbers), the text after the closing line, and the numbers of the
/// opening and closing lines.
struct Parts<'a> {
    head: &'a str,
    lines: Vec<(usize, &'a str)>,
    tail: &'a str,
    list_lines: (usize, usize),
}

fn split_fingerprints(text: &str) -> Option<Parts<'_>> {
    let open_at = text.find(&format!("\n{LIST_OPEN_LINE}\n"))? + 1;
    let body_start = open_at + LIST_OPEN_LINE.len() + 1;
    // From the line break that ends the opening line: an empty list closes on the next line.
    let close_at = body_start + text[body_start - 1..].find(&format!("\n{LIST_CLOSE_LINE}\n"))?;
    let open_line = text[..open_at].matches('\n').count() + 1;
    let lines: Vec<(usize, &str)> = text
        .get(body_start..close_at.saturating_sub(1))
        .unwrap_or("")
        .split('\n')
        .enumerate()
        .map(|(i, l)| (open_line + 1 + i, l))
        .filter(|(_, l)| !l.trim().is_empty())
        .collect();
    if !lines.iter().all(|(_, l)| is_fingerprint_line(l)) {
        return None;
    }
    let close_line = open_line + 1 + text[body_start..close_at].matches('\n').count();
    let tail = &text[close_at + LIST_CLOSE_LINE.len() + 1..];
    Some(Parts { head: &text[..open_at], lines, tail, list_lines: (open_line, close_line) })
}

/// The message of a RON error, for the tests of its wording.
#[cfg(test)]
pub(super) fn parse_error_for_tests(e: &ron::error::SpannedError) -> SurveyError {
    parse_error(e, "x.ron", 0, 0)
}

/// The fast reader, for the tests that hold it to the RON parser.
#[cfg(test)]
pub(super) fn fast_fingerprint_for_tests(item: &str) -> Option<Fingerprint> {
    fast::fingerprint(item, &mut fast::Names::default())
}

/// A reader of fingerprint lines exactly as [`to_ron`] writes them, ten times the RON parser's speed. Anything
/// else (another field order, an escaped string, a comment) gives `None`, and the line goes to the RON parser,
/// which reads it or says where it is wrong.
mod fast {
    use crate::survey::{Fingerprint, Heard, Name};

    /// The names of the last fingerprint read, whose allocations the next one shares where it repeats them.
    #[derive(Debug, Default)]
    pub(super) struct Names {
        floor: Option<Name>,
        time: Option<Name>,
        receiver: Option<Name>,
    }

    struct Cursor<'a> {
        rest: &'a str,
    }

    impl<'a> Cursor<'a> {
        fn expect(&mut self, literal: &str) -> Option<()> {
            self.rest = self.rest.strip_prefix(literal)?;
            Some(())
        }

        /// A token up to the next `,`, `)` or `]`.
        fn token(&mut self) -> Option<&'a str> {
            let end = self.rest.find([',', ')', ']'])?;
            let (token, rest) = self.rest.split_at(end);
            self.rest = rest;
            Some(token)
        }

        fn number(&mut self) -> Option<f64> {
            self.token()?.parse().ok()
        }

        fn count(&mut self) -> Option<u32> {
            self.token()?.parse().ok()
        }

        /// A string without escapes.
        fn string(&mut self) -> Option<&'a str> {
            let inner = self.rest.strip_prefix('"')?;
            let end = inner.find('"')?;
            let text = &inner[..end];
            if text.contains('\\') {
                return None;
            }
            self.rest = &inner[end + 1..];
            Some(text)
        }
    }

    pub(super) fn fingerprint(item: &str, names: &mut Names) -> Option<Fingerprint> {
        let mut c = Cursor { rest: item };
        c.expect("(x_m: ")?;
        let x_m = c.number()?;
        c.expect(", y_m: ")?;
        let y_m = c.number()?;
        c.expect(", z_m: ")?;
        let z_m = c.number()?;
        c.expect(", floor: ")?;
        let floor = Name::reuse(c.string()?, &mut names.floor);
        let heading_deg = if c.expect(", heading_deg: Some(").is_some() {
            let h = c.number()?;
            c.expect(")")?;
            Some(h)
        } else {
            None
        };
        c.expect(", time: ")?;
        let time = Name::reuse(c.string()?, &mut names.time);
        c.expect(", receiver: ")?;
        let receiver = Name::reuse(c.string()?, &mut names.receiver);
        c.expect(", dwell_s: ")?;
        let dwell_s = c.number()?;
        c.expect(", heard: [")?;
        // Exactly as many as the line holds: most fingerprints of a large map hear few beacons, or none.
        let mut heard = Vec::with_capacity(c.rest.matches("(id: ").count());
        while c.expect("]").is_none() {
            if !heard.is_empty() {
                c.expect(", ")?;
            }
            c.expect("(id: ")?;
            let id = c.string()?.parse().ok()?;
            c.expect(", mean_dbfs: ")?;
            let mean_dbfs = c.number()?;
            c.expect(", std_db: ")?;
            let std_db = c.number()?;
            c.expect(", frames_ok: ")?;
            let frames_ok = c.count()?;
            c.expect(", frames_bad: ")?;
            let frames_bad = c.count()?;
            c.expect(")")?;
            heard.push(Heard { id, mean_dbfs, std_db, frames_ok, frames_bad });
        }
        c.expect(")")?;
        c.rest.is_empty().then_some(Fingerprint { x_m, y_m, z_m, floor, heading_deg, time, receiver, dwell_s, heard })
    }
}
