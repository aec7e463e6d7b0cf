#!/usr/bin/env bash
# Seeds fuzz/corpus/NAME/ for every fuzz target: signals and surveys made by the project's own simulator
# (the lumisurvey binary, built in the root target folder), a few hand-written decode inputs, and the
# committed regressions. The corpus is not committed (fuzz/.gitignore); running this again refreshes the
# seeds and keeps what fuzzing added.
set -euo pipefail

fuzz=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$fuzz")
corpus=$fuzz/corpus
cargo=${CARGO:-cargo}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cd "$root"
$cargo build -q -p lumisurvey
target_dir=$($cargo metadata -q --format-version 1 --no-deps | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')
bin=$target_dir/debug/lumisurvey
lumisurvey() { "$bin" "$@" >/dev/null 2>&1 || { echo "seed.sh: lumisurvey $* failed" >&2; exit 1; }; }

for t in wav survey_load survey_split survey_file csv_import decode beacon_id journal; do mkdir -p "$corpus/$t"; done

# WAV files: every mode, 16-bit and float, a few sample rates, clock error, flicker, an inverting amplifier.
audio() { local name=$1; shift; lumisurvey simulate audio -o "$work/$name.wav" --seconds 0.2 "$@"; }
audio manchester_48k
audio manchester_44k1_float_invert_clock --sample-rate 44100 --float --invert --clock-ppm 20000
audio manchester_8k_flicker_dc --sample-rate 8000 --chip-rate 2000 --flicker-db 10 --hpf-hz 0
audio manchester_48k_float --float --id 0xbeef
audio manchester_192k_float_noisy --sample-rate 192000 --float --snr-db 5 --seed 7
audio nrz_96k --sample-rate 96000 --chip-rate 8000 --id p:0f3a9c55
audio nrz_48k_float --mode nrz-pattern --float
audio tone_22k_float --sample-rate 22050 --id f:2500 --float
audio tone_48k --mode tone
cp "$work"/*.wav "$corpus/wav/"

# A survey of a small room, its CSV export and query points; the demo survey; one-line journals over them.
lumisurvey simulate survey -o "$work/small.ron" --room 3x2 --grid-m 1 --queries "$work/queries.csv" --query-count 5
lumisurvey survey export "$work/small.ron" -o "$work/small.csv"
for t in survey_load survey_split survey_file; do cp "$work/small.ron" "$root/surveys/demo.ron" "$corpus/$t/"; done
cp "$work/small.csv" "$work/queries.csv" "$corpus/csv_import/"
{
    printf 'Base(Untitled(%s))\n' "$(tr -d '\n' <"$work/small.ron")"
    printf 'Edit((what: "delete", changes: [Fingerprint(index: 0, before: Some(%s), after: None)]))\n' \
        "$(sed -n '/^    fingerprints: \[/{n;s/^ *//;s/,$//;p;q}' "$work/small.ron")"
} >"$corpus/journal/small_untitled.journal"
printf 'Base(File(path: "small.ron", modified: "2026-01-01T00:00:00Z"))\n' >"$corpus/journal/file_base.journal"

# Beacon IDs: those of the small survey and one of each form.
n=0
for id in 0x1234 0xBEEF p:0f3a9c55 p:0123456789abcdef p:1e f:2500 f:8000 $(head -1 "$work/small.csv" | tr ',' ' '); do
    printf '%s' "$id" >"$corpus/beacon_id/id_$((n += 1))"
done

# Decode: a 24-byte header (see fuzz/src/targets.rs, `decode`), then the float samples of a simulated WAV
# (its 44-byte header cut off). Header: flags (mode | 0x80 inverted | 0x40 traced | 0x20 sample rate f64 |
# 0x10 chip rate f64), sample-rate index, chip rate u16, pattern byte, three chunk bytes, two f64.
decode_seed() { # NAME HEADER-HEX WAV
    { printf '%b' "$2"; head -c 16 /dev/zero; tail -c +45 "$work/$3.wav"; } >"$corpus/decode/$1"
}
decode_seed manchester_48k '\x00\x07\xa0\x0f\x06\x03\x0a\xff' manchester_48k_float
decode_seed manchester_48k_traced_chunks_1 '\x40\x07\xa0\x0f\x06\x00\x00\x00' manchester_48k_float
decode_seed manchester_44k1_inverted '\x80\x06\xa0\x0f\x06\x10\x01\x40' manchester_44k1_float_invert_clock
decode_seed manchester_192k '\x00\x0b\xa0\x0f\x06\x20\x30\x40' manchester_192k_float_noisy
decode_seed nrz_48k_32_bits '\x01\x07\xa0\x0f\x06\x05\x50\x02' nrz_48k_float
decode_seed nrz_48k_traced '\x41\x07\xa0\x0f\x06\x05\x50\x02' nrz_48k_float
decode_seed tone_22k '\x02\x03\xa0\x0f\x06\x07\x11\xff' tone_22k_float
{ printf '\x20\x00\xa0\x0f\x06\x03\x0a\xff\x00\x00\x00\x00\x00\x70\xe7\x40'; head -c 8 /dev/zero
  tail -c +45 "$work/manchester_48k_float.wav"; } >"$corpus/decode/manchester_48k_as_f64"
{ printf '\x10\x07\xa0\x0f\x06\x03\x0a\xff'; head -c 8 /dev/zero; printf '\x00\x00\x00\x00\x00\x00\xf0\x7f'
  tail -c +45 "$work/manchester_48k_float.wav"; } >"$corpus/decode/chip_rate_inf"
{ printf '\x00\x07\xa0\x0f\x06\x03\x0a\xff'; head -c 16 /dev/zero
  for _ in 1 2 3 4 5 6 7 8; do printf '\x00\x00\xc0\x7f\x00\x00\x80\x7f\x00\x00\x80\xff\x00\x00\x00\x3f'; done
} >"$corpus/decode/nan_inf_samples"

# The regressions are good seeds too.
for dir in "$fuzz"/regressions/*/; do cp "$dir"* "$corpus/$(basename "$dir")/"; done

for t in "$corpus"/*/; do printf '%-14s %4d seeds\n' "$(basename "$t")" "$(find "$t" -type f | wc -l)"; done
