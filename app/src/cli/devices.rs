//! `lumisurvey devices`: the input devices, with their sample rates and channels.

use crate::capture::input_devices;

pub fn run() -> anyhow::Result<()> {
    let devices = input_devices()?;
    if devices.is_empty() {
        say!("no input device");
    }
    for d in &devices {
        let default = if d.is_default { " (default)" } else { "" };
        say!("{}{default}", d.name);
        say!("  id: {}", d.id);
        if let Some((rate, channels, format)) = &d.default_config {
            say!("  default: {rate} Hz, {channels} channel(s), {format}");
        }
        let rates: Vec<String> = d
            .sample_rates
            .iter()
            .map(|&(lo, hi)| if lo == hi { format!("{lo}") } else { format!("{lo}-{hi}") })
            .collect();
        let rates = if rates.is_empty() { "none reported".to_owned() } else { rates.join(", ") };
        say!("  sample rates: {rates} Hz; channels: {}", ranges(&d.channels));
    }
    Ok(())
}

/// `1, 2, 3, 5` as `1-3, 5`.
fn ranges(values: &[u16]) -> String {
    let mut sorted = values.to_vec();
    sorted.sort_unstable();
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i;
        while j + 1 < sorted.len() && sorted[j + 1] == sorted[j] + 1 {
            j += 1;
        }
        parts.push(if j > i { format!("{}-{}", sorted[i], sorted[j]) } else { sorted[i].to_string() });
        i = j + 1;
    }
    if parts.is_empty() { "none reported".into() } else { parts.join(", ") }
}

#[cfg(test)]
mod tests {
    #[test]
    fn ranges_are_compact() {
        assert_eq!(super::ranges(&[3, 1, 2, 5, 7, 8]), "1-3, 5, 7-8");
        assert_eq!(super::ranges(&[]), "none reported");
    }
}
