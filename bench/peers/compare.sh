#!/usr/bin/env bash
# Measures sinew and the peer solvers on the pose IK protocol back to back, on one core, so that
# the figures come from one run on one machine. Needs the peers installed in Python environments:
#   python3 -m venv /tmp/rtb && /tmp/rtb/bin/pip install roboticstoolbox-python==1.5.0 numpy==2.4.6
#   python3 -m venv /tmp/tracik && /tmp/tracik/bin/pip install pytracik==0.0.3
# Usage: bench/peers/compare.sh [RTB_PYTHON] [TRACIK_PYTHON] [CORE]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
rtb=${1:-/tmp/rtb/bin/python}
tracik=${2:-/tmp/tracik/bin/python}
core=${3:-1}
cargo build --release -q
arms=("franka_panda.urdf panda_link0 panda_link8 panda" "kuka_iiwa14.urdf lbr_iiwa_link_0 lbr_iiwa_link_7 iiwa" "ur5.urdf base_link tool0 ur5")
for start in mid random; do
  for a in "${arms[@]}"; do
    set -- $a
    echo "== $4, start $start   (load: $(cut -d' ' -f1-3 /proc/loadavg))"
    printf 'sinew arm      '; taskset -c "$core" target/release/sinew bench arm "data/urdf/$1" --base "$2" --tip "$3" --targets "data/bench/$4.csv" --start "$start" --json
    if [ -x "$rtb" ]; then
      printf 'rtb ik_LM      '; taskset -c "$core" "$rtb" bench/peers/rtb_ik_lm.py --urdf "data/urdf/$1" --base "$2" --tip "$3" --targets "data/bench/$4.csv" --start "$start" --json
    fi
    if [ -x "$tracik" ]; then
      printf 'trac-ik 1e-5   '; taskset -c "$core" "$tracik" bench/peers/tracik.py --urdf "data/urdf/$1" --base "$2" --tip "$3" --targets "data/bench/$4.csv" --start "$start" --eps 1e-5 --json
    fi
  done
done
