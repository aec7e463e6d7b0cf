//! Plain names for the input devices cpal lists. Under ALSA one sound card appears many times over
//! (`hw:`, `plughw:`, `sysdefault:`, `front:`, `dsnoop:` ...), each named by the card's description, and the
//! sound servers and plugins by a long sentence; here each becomes a short name in a group, the raw name
//! kept for a tooltip.

/// What kind of input a device is, in the order the source panel lists them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Group {
    /// The system's default, or a sound server (PulseAudio, `PipeWire`, JACK): where a microphone usually is.
    Server,
    /// One sound card's input, by one of ALSA's ways to it.
    Card,
    /// An ALSA plugin (rate converters, channel mixers, the null device): seldom what is wanted.
    Plugin,
}

impl Group {
    pub const ALL: [Self; 3] = [Self::Server, Self::Card, Self::Plugin];

    pub fn heading(self) -> &'static str {
        match self {
            Self::Server => "System and sound servers",
            Self::Card => "Sound cards",
            Self::Plugin => "ALSA plugins",
        }
    }
}

/// A device's plain name and group, from its cpal ID (`alsa:front:CARD=PCH,DEV=0`) and name (the first line
/// of ALSA's description: `HDA Intel PCH, ALC3246 Analog`).
pub fn plain_name(id: &str, name: &str) -> (String, Group) {
    let Some(pcm) = id.strip_prefix("alsa:").or_else(|| id.strip_prefix("ALSA:")) else {
        // Another host's device (Core Audio, WASAPI): one name a device already.
        return (if name.is_empty() { id.to_owned() } else { name.to_owned() }, Group::Card);
    };
    let (kind, args) = pcm.split_once(':').unwrap_or((pcm, ""));
    let server = |plain: &str| (plain.to_owned(), Group::Server);
    match kind {
        "default" => return server("System default"),
        "pulse" => return server("PulseAudio"),
        "pipewire" => return server("PipeWire"),
        "jack" => return server("JACK"),
        _ => {}
    }
    if let Some(card) = card_of(args) {
        return (card_name(kind, card, args, name), Group::Card);
    }
    let plain = match kind {
        "null" => "Silence (null device)".to_owned(),
        "lavrate" | "samplerate" | "speexrate" => format!("Rate converter ({kind})"),
        "upmix" => "Channel upmix".to_owned(),
        "vdownmix" => "Channel downmix".to_owned(),
        "oss" => "OSS emulation".to_owned(),
        _ if name.chars().count() <= 32 && !name.is_empty() => name.to_owned(),
        _ => pcm.to_owned(),
    };
    (plain, Group::Plugin)
}

/// `PCH` of `CARD=PCH,DEV=0`.
fn card_of(args: &str) -> Option<&str> {
    args.split(',').find_map(|a| a.strip_prefix("CARD=")).filter(|c| !c.is_empty())
}

/// `HDA Intel PCH: ALC3246 Analog (front)`: the card's description (its first part, the card, then the
/// device), and how ALSA gets to it in words.
fn card_name(kind: &str, card: &str, args: &str, name: &str) -> String {
    let described =
        if name.is_empty() || name.contains("CARD=") { card.to_owned() } else { name.replacen(", ", ": ", 1) };
    let way = match kind {
        "hw" => "direct, no conversion".to_owned(),
        "plughw" => "converted".to_owned(),
        "sysdefault" => "card default".to_owned(),
        "front" => "front".to_owned(),
        "dsnoop" => "shared".to_owned(),
        other => other.to_owned(),
    };
    let device = args.split(',').find_map(|a| a.strip_prefix("DEV=")).filter(|d| *d != "0");
    match device {
        Some(dev) => format!("{described} ({way}, device {dev})"),
        None => format!("{described} ({way})"),
    }
}

/// `1-2, 4, 6-8`: whole numbers collapsed into runs, ascending, each once.
pub fn runs(values: &[u32]) -> String {
    let mut v = values.to_vec();
    v.sort_unstable();
    v.dedup();
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let start = v[i];
        while i + 1 < v.len() && v[i + 1] == v[i] + 1 {
            i += 1;
        }
        parts.push(if v[i] == start { start.to_string() } else { format!("{start}-{}", v[i]) });
        i += 1;
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alsa_names_become_plain_names_in_groups() {
        let card = "HDA Intel PCH, ALC3246 Analog";
        let cases = [
            (
                "alsa:default",
                "Default ALSA Output (currently PulseAudio Sound Server)",
                "System default",
                Group::Server,
            ),
            ("alsa:pulse", "PulseAudio Sound Server", "PulseAudio", Group::Server),
            ("alsa:pipewire", "PipeWire Sound Server", "PipeWire", Group::Server),
            ("alsa:sysdefault:CARD=PCH", card, "HDA Intel PCH: ALC3246 Analog (card default)", Group::Card),
            ("alsa:front:CARD=PCH,DEV=0", card, "HDA Intel PCH: ALC3246 Analog (front)", Group::Card),
            (
                "alsa:hw:CARD=PCH,DEV=2",
                card,
                "HDA Intel PCH: ALC3246 Analog (direct, no conversion, device 2)",
                Group::Card,
            ),
            (
                "alsa:plughw:CARD=Device,DEV=0",
                "USB Audio Device, USB Audio",
                "USB Audio Device: USB Audio (converted)",
                Group::Card,
            ),
            // No description: the card's name from the ID.
            ("alsa:dsnoop:CARD=PCH,DEV=0", "dsnoop:CARD=PCH,DEV=0", "PCH (shared)", Group::Card),
            (
                "alsa:null",
                "Discard all samples (playback) or generate zero samples (capture)",
                "Silence (null device)",
                Group::Plugin,
            ),
            (
                "alsa:speexrate",
                "Rate Converter Plugin Using Speex Resampler",
                "Rate converter (speexrate)",
                Group::Plugin,
            ),
            ("alsa:surround71:CARD=PCH,DEV=0", card, "HDA Intel PCH: ALC3246 Analog (surround71)", Group::Card),
            ("alsa:a52", "Plugin to convert multichannel stream to A52 (AC3) bitstream", "a52", Group::Plugin),
            ("coreaudio:BuiltInMic", "MacBook Pro Microphone", "MacBook Pro Microphone", Group::Card),
        ];
        for (id, name, plain, group) in cases {
            assert_eq!(plain_name(id, name), (plain.to_owned(), group), "{id}");
        }
    }

    #[test]
    fn numbers_collapse_into_runs() {
        let all: Vec<u32> = (1..=64).collect();
        assert_eq!(runs(&all), "1-64");
        assert_eq!(runs(&[8, 2, 1, 4, 6, 7, 2]), "1-2, 4, 6-8");
        assert_eq!(runs(&[]), "");
    }
}
