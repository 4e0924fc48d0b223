#!/usr/bin/env python3
"""Reference outputs of the MCCNN's audio front end from soxr, SciPy and librosa.

    python3 .ci/frontends_reference.py --write tests/data/frontends
    python3 .ci/frontends_reference.py --check tests/data/frontends

The inputs are recorded sound, made once with Debian's espeak-ng and sox:

    espeak-ng -w speech-22050.wav "Four of ten coins for you."
    sox -n -r 44100 -b 16 sweep-44100.wav synth 0.75 sine 50-7000 gain -6

`--write` writes beside them what the reference implementations make of
them: each input resampled to 16 kHz by soxr (the resampler librosa uses,
at its very-high quality) as a 32-bit float WAV, and the engine's
spectrogram of the resampled speech computed with SciPy and librosa
(pre-emphasis 0.97 as `scipy.signal.lfilter`, 512-sample Hamming frames
every 117 samples without centring as `librosa.stft`, the power spectrum
through `librosa.filters.mel` with the HTK scale and no norm, 0 to 8 kHz,
then log(1e-6 + energy)), one row per 500 ms chunk and Mel bin. `--check`
recomputes everything with the installed packages and fails on any
difference above 1e-5, so the files the Rust tests compare against are the
references' own.
"""

import argparse
import csv
import sys
from pathlib import Path

import librosa
import numpy as np
import scipy.io.wavfile
import scipy.signal
import soxr

RATE = 16_000
CHUNK = 8_000
FRAME = 512
HOP = 117
FRAMES = 65
MEL_BINS = 64
INPUTS = {"speech-22050.wav": "speech-soxr-16000.wav", "sweep-44100.wav": "sweep-soxr-16000.wav"}
SPECTROGRAM = "speech-spectrogram-librosa.csv"


def read(path):
    rate, x = scipy.io.wavfile.read(path)
    if x.dtype == np.int16:
        x = x.astype(np.float64) / 32768.0
    return rate, np.asarray(x, dtype=np.float64)


def resampled(path):
    rate, x = read(path)
    return soxr.resample(x, rate, RATE, quality="VHQ").astype(np.float32)


def spectrogram(samples):
    """Rows (chunk, Mel bin, 65 log energies) as the engine's `MelSpectrogram::chunks`."""
    # Symmetric Hamming window (denominator FRAME - 1), as the engine's.
    window = scipy.signal.get_window("hamming", FRAME, fftbins=False)
    mel = librosa.filters.mel(sr=RATE, n_fft=FRAME, n_mels=MEL_BINS, fmin=0.0, fmax=RATE / 2, htk=True, norm=None)
    rows = []
    starts = [s for s in range(0, len(samples), CHUNK) if 2 * len(samples[s : s + CHUNK]) >= CHUNK]
    for c, s in enumerate(starts):
        x = np.zeros(CHUNK)
        part = samples[s : s + CHUNK].astype(np.float64)
        x[: len(part)] = part
        # y[n] = x[n] - 0.97 x[n-1] within the chunk, the first sample as is.
        y = scipy.signal.lfilter([1.0, -0.97], [1.0], x)
        stft = librosa.stft(y, n_fft=FRAME, hop_length=HOP, win_length=FRAME, window=window, center=False)
        assert stft.shape[1] == FRAMES, stft.shape
        energy = mel @ (np.abs(stft) ** 2)
        logmel = np.log(1e-6 + energy)
        for m in range(MEL_BINS):
            rows.append([c, m] + [float(v) for v in logmel[m]])
    return rows


def write_wav(path, x):
    scipy.io.wavfile.write(path, RATE, x.astype(np.float32))


def main():
    parser = argparse.ArgumentParser()
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path)
    group.add_argument("--check", type=Path)
    args = parser.parse_args()
    folder = args.write or args.check
    failures = 0
    speech = None
    for source, target in INPUTS.items():
        out = resampled(folder / source)
        if source.startswith("speech"):
            speech = out
        if args.write:
            write_wav(folder / target, out)
        else:
            _, have = read(folder / target)
            worst = float(np.max(np.abs(have - out))) if len(have) == len(out) else float("inf")
            print(f"{target}: {len(out)} samples, largest difference from soxr {worst:.3g}")
            failures += worst > 1e-5
    rows = spectrogram(speech)
    if args.write:
        with open(folder / SPECTROGRAM, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["chunk", "mel"] + [f"t{t}" for t in range(FRAMES)])
            for r in rows:
                w.writerow(r[:2] + [f"{v:.6f}" for v in r[2:]])
        print(f"wrote {folder} ({len(rows)} spectrogram rows)")
    else:
        with open(folder / SPECTROGRAM) as f:
            have = [[float(v) for v in r[2:]] for r in list(csv.reader(f))[1:]]
        want = np.array([r[2:] for r in rows])
        worst = float(np.max(np.abs(np.array(have) - want))) if len(have) == len(rows) else float("inf")
        print(f"{SPECTROGRAM}: {len(rows)} rows, largest difference from SciPy and librosa {worst:.3g}")
        # The file holds six decimals.
        failures += worst > 1e-5 + 5e-7
    print(f"soxr {soxr.__version__}, librosa {librosa.__version__}, scipy {scipy.__version__}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
