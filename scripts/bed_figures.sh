#!/usr/bin/env bash
# The bed figures of docs/visualisation.md, for the paper's bed at k = 6:
#   bed_k6_frame.png      one frame of `vibroseg animate` (t = 4.6 s), extracted from the mp4
#   bed_k6_snapshots.png  `vibroseg snapshot` at t = 0, 2, 4, 6 s
#   bed_k6_fields.png     `vibroseg fields` (+ bed_k6_fields.csv / .npz, the numbers)
# The run (about 20 s of CPU) is made first unless RUN already holds it:
#   vibroseg run --k 6 --seed 1 --preset fast --duration 6 --out RUN
# Usage, from the repository root: scripts/bed_figures.sh [RUN]   (RUN: default runs/viz-k6,
# inside the checkout and ignored by git); the figures go to docs/figures/.
set -euo pipefail
here="$(cd "$(dirname "$0")/../docs/figures" && pwd)"
PYTHON="${PYTHON:-.venv/bin/python}"
VIBROSEG="${VIBROSEG:-.venv/bin/vibroseg}"
RUN="${1:-runs/viz-k6}"
FRAME_T=4.6
if [ ! -f "$RUN/samples.npz" ]; then
    "$VIBROSEG" run --k 6 --seed 1 --preset fast --duration 6 --out "$RUN" --no-progress
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$VIBROSEG" animate "$RUN" --out "$tmp/bed.mp4" --no-progress
"$PYTHON" - "$RUN" "$tmp/bed.mp4" "$here/bed_k6_frame.png" "$FRAME_T" <<'PY'
import sys

import imageio.v2 as iio2
import imageio.v3 as iio
import numpy as np

from vibroseg.rundir import RunDir

run, video, out, t = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
frame = int(np.argmin(np.abs(RunDir(run).samples["t"] - t)))  # --every 1: frame = sample
with iio2.get_reader(video, format="FFMPEG") as reader:
    iio.imwrite(out, reader.get_data(frame))
print(f"-> {out} (frame {frame})")
PY
"$VIBROSEG" snapshot "$RUN" --t 0,2,4,6 --out "$here/bed_k6_snapshots.png"
"$VIBROSEG" fields "$RUN" --out "$here/bed_k6_fields.png"
