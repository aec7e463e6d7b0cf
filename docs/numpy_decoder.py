"""The numpy side of the README's speed comparison: the paper's Manchester decoder (Liu et al., Section IV),
vectorized, with the paper's global threshold or an adaptive one (the mean of the two frames' worth of samples
from a frame before each sample), run in-process on a WAV file. Prints the best of `--runs` decodings (the file
read apart) and the IDs found, with how many frames of each passed their CRC (FRAME.md).

    lumisurvey simulate audio --seconds 60 -o m60.wav
    python3 docs/numpy_decoder.py m60.wav --threshold adaptive --runs 25

The steps are the paper's, as `core/src/audio/paper.rs` takes them: binarize; a chip of `Lu = Fs / Fc`
samples, rounded; the start point maximizing Eq. 2 (`sum_i |S_o(i) - Lu/2|`, every start point at once from
a cumulative sum); each interval a chip by majority; then every 54-chip window that opens with the sync (in
either polarity, as FRAME.md asks of a Manchester receiver) and holds valid Manchester is read and checked by
its CRC-8/SMBUS. Every step is whole-array numpy; only the final tally is Python. Both polarities' frames are
counted (`paper.rs` keeps the polarity with more good frames and reads on a frame after each good one); on a
clean capture the counts agree (4443 frames of 0x1234 on the 60 s file above, as `decode-audio --decoder
paper` finds).
"""

import argparse
import math
import os
import time
import wave

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

SYNC = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
FRAME_CHIPS = 54
BITS = 24


def crc8_table():
    table = np.zeros(256, dtype=np.uint8)
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table[byte] = crc
    return table


CRC8 = crc8_table()
assert CRC8[CRC8[0x12] ^ 0x34] == 0xF1, "FRAME.md's vector: ID 0x1234 has CRC 0xf1"


def read_wav(path):
    """The first channel of a 16-bit PCM WAV, in full-scale units, and its sample rate; a file that is not
    one ends the script with one line saying why."""
    try:
        with wave.open(path) as w:
            if w.getsampwidth() != 2:
                raise SystemExit(f"{path}: {8 * w.getsampwidth()}-bit samples; this reads 16-bit PCM")
            # No more frames than the file can hold, whatever its header claims.
            frame_bytes = 2 * w.getnchannels()
            frames = min(w.getnframes(), os.path.getsize(path) // frame_bytes)
            raw = np.frombuffer(w.readframes(frames), dtype="<i2")
            x = raw[: len(raw) // w.getnchannels() * w.getnchannels() : w.getnchannels()]
            return x.astype(np.float32) / 32768.0, w.getframerate()
    except (OSError, EOFError, wave.Error) as e:
        raise SystemExit(f"{path}: not a readable WAV file ({e})") from None


def prefix_sums(values, dtype):
    """`[0, v0, v0 + v1, ..]`, summed in `dtype` straight into place (no copy of the capture-long array)."""
    out = np.empty(len(values) + 1, dtype=dtype)
    out[0] = 0
    np.cumsum(values, dtype=dtype, out=out[1:])
    return out


def above_local_mean(x, half):
    """Whether each sample `i` is above the mean of samples `i - half .. i + half - 1` (fewer at the ends)."""
    c = prefix_sums(x, np.float64)
    n = len(x)
    if n <= 2 * half:
        i = np.arange(n)
        lo, hi = np.maximum(i - half, 0), np.minimum(i + half, n)
        return x > (c[hi] - c[lo]) / (hi - lo)
    binary = np.empty(n, dtype=bool)
    # Inside, the window is whole: compare the sample times its width with the window's sum, no division.
    binary[half : n - half + 1] = x[half : n - half + 1] * (2.0 * half) > c[2 * half :] - c[: n - 2 * half + 1]
    for i in (np.arange(half), np.arange(n - half + 1, n)):
        lo, hi = np.maximum(i - half, 0), np.minimum(i + half, n)
        binary[i] = x[i] > (c[hi] - c[lo]) / (hi - lo)
    return binary


def decode(x, fs, chip_rate, adaptive):
    """The chip index and ID of every frame that passes its CRC."""
    unit = max(1, round(fs / chip_rate))
    if adaptive:
        binary = above_local_mean(x, FRAME_CHIPS * unit)
    else:
        binary = x > x.mean(dtype=np.float64)
    ones = prefix_sums(binary, np.int32)
    counts = ones[unit:] - ones[:-unit]  # ones in [i, i + Lu)
    # Eq. 2 for every start point: |2 S_o - Lu| summed over the intervals of each (in place: the arrays are
    # the size of the capture, and a temporary less is a pass over memory less). Interval positions run to
    # the capture's last whole one; the rows of Lu take all but the last few, which go to their start points.
    deviation = 2 * counts - unit
    np.abs(deviation, out=deviation)
    whole = len(deviation) // unit * unit
    scores = deviation[:whole].reshape(-1, unit).sum(axis=0)
    scores[: len(deviation) - whole] += deviation[whole:]
    start = int(np.argmax(scores))
    chips = (2 * counts[start::unit] > unit).astype(np.uint8)
    if len(chips) < FRAME_CHIPS:
        return []
    windows = sliding_window_view(chips, FRAME_CHIPS)
    found = []
    for sync, flip in ((SYNC, 0), (1 - SYNC, 1)):
        at = np.nonzero((windows[:, :6] == sync).all(axis=1))[0]
        pairs = windows[at, 6:].reshape(len(at), BITS, 2)
        manchester = (pairs[:, :, 0] != pairs[:, :, 1]).all(axis=1)
        at, pairs = at[manchester], pairs[manchester]
        bits = (pairs[:, :, 1] ^ flip).astype(np.int64)  # bit 1 is chips `0 1`
        word = bits @ (1 << np.arange(BITS - 1, -1, -1))
        ident, crc = word >> 8, word & 0xFF
        good = (CRC8[CRC8[ident >> 8] ^ (ident & 0xFF)] == crc) & (ident != 0) & (ident != 0xFFFF)
        found.extend(zip(at[good].tolist(), ident[good].tolist()))
    return sorted(found)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("wav")
    parser.add_argument("--chip-rate", type=float, default=4000.0)
    parser.add_argument("--threshold", choices=("global", "adaptive"), default="adaptive")
    parser.add_argument("--runs", type=int, default=25)
    args = parser.parse_args()
    x, fs = read_wav(args.wav)
    # FRAME.md's chip rates, and at least two samples a chip.
    if not (math.isfinite(args.chip_rate) and 1000.0 <= args.chip_rate <= min(8000.0, fs / 2)):
        raise SystemExit(f"chip rate {args.chip_rate}: it must be from 1000 to 8000 chips/s, at most half of {fs} Hz")
    runs = max(1, args.runs)
    best, found = float("inf"), []
    for _ in range(runs):
        began = time.perf_counter()
        found = decode(x, fs, args.chip_rate, args.threshold == "adaptive")
        best = min(best, time.perf_counter() - began)
    tally = {}
    for _, ident in found:
        tally[ident] = tally.get(ident, 0) + 1
    seconds = len(x) / fs
    print(f"numpy {np.__version__}, {args.threshold} threshold: {seconds:.1f} s of audio decoded in "
          f"{best * 1e3:.1f} ms (best of {runs}), {seconds / best:,.0f}x real time")
    for ident, frames in sorted(tally.items()):
        print(f"0x{ident:04x}: {frames} frames")


if __name__ == "__main__":
    main()
