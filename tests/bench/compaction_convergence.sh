#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Speed against error for `clumpkit compact`: %Gmm at N_ini, N_des and N_max of one mixture against the
# gyration period (x1, x2, x4 of the mixture's), the time step (x0.5, through time_step_safety) and, with a
# film mastic, its viscosity (x0.5 and x2: how much the calibrated value matters), with the wall time of
# each run and, when the mixture names a laboratory curve, the difference to the laboratory at N_des.
# The resumed runs skip the settling, so their wall times are the procedure's alone.
# The period runs start from the same settled specimen (--resume settled.bin, which lets the procedure
# change; the settling does not depend on the period, a film's included). The time-step and viscosity runs
# settle their own, since both shape the specimen.
#
#   tests/bench/compaction_convergence.sh MIXTURE.json          2 threads, build/bin/clumpkit
#   THREADS=1 OUT=/tmp/conv PERIODS="1 2" tests/bench/compaction_convergence.sh data/mixtures/tfhrc-control.json
# Prints a Markdown table to stdout and writes OUT/convergence.csv. Needs jq.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
mixture=${1:?usage: compaction_convergence.sh MIXTURE.json}
mixture=$(cd "$(dirname "$mixture")" && pwd)/$(basename "$mixture")
clumpkit=${CLUMPKIT:-$repo/build/bin/clumpkit}
threads=${THREADS:-2}
out=${OUT:-$(mktemp -d)}
periods=${PERIODS:-1 2 4}
mkdir -p "$out"
base_dir=$(dirname "$mixture")
period=$(jq -r '.procedure.period_s // 0.01' "$mixture")
safety=$(jq -r '.time_step_safety // 0.5' "$mixture")
film=$(jq -r '.mastic.model // "none"' "$mixture")

mul() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.10g", a * b }'; }
# A variant of the mixture beside the original (relative paths in it stay valid).
variant() {  # name jq-filter
  local path="$base_dir/.convergence_$1.json"
  jq "$2" "$mixture" > "$path"
  echo "$path"
}
run() {  # name mixture [resume]
  local dir="$out/$1"
  rm -rf "$dir"
  if [ -n "${3:-}" ]; then
    "$clumpkit" compact "$2" -o "$dir" --threads "$threads" --resume "$3" > "$out/$1.log" 2>&1
  else
    "$clumpkit" compact "$2" -o "$dir" --threads "$threads" > "$out/$1.log" 2>&1
  fi
  echo "$dir/summary.json"
}
row() {  # label summary
  jq -r --arg name "$1" '[$name, .gmm_percent.n_ini, .gmm_percent.n_des, .gmm_percent.n_max,
      (.laboratory.difference_at_n_des // "n/a"), .stage_wall_time_s.compaction, .wall_time_s] | @csv' "$2"
}

echo "label,n_ini,n_des,n_max,lab_difference_at_n_des,compaction_s,wall_s" > "$out/convergence.csv"
first=""
for x in $periods; do
  p=$(mul "$period" "$x")
  m=$(variant "period_x$x" ".procedure.period_s = $p")
  if [ -z "$first" ]; then
    s=$(run "period_x$x" "$m")
    first="$out/period_x$x/settled.bin"
  else
    s=$(run "period_x$x" "$m" "$first")
  fi
  row "period x$x ($p s)" "$s" >> "$out/convergence.csv"
done
m=$(variant "dt_half" ".time_step_safety = $(mul "$safety" 0.5)")
row "time step x0.5" "$(run dt_half "$m")" >> "$out/convergence.csv"
if [ "$film" = "film" ]; then
  eta=$(jq -r '.mastic.viscosity_pa_s // 1000' "$mixture")
  for f in 0.5 2; do
    m=$(variant "eta_x$f" ".mastic.viscosity_pa_s = $(mul "$eta" "$f")")
    row "viscosity x$f" "$(run "eta_x$f" "$m")" >> "$out/convergence.csv"
  done
fi
rm -f "$base_dir"/.convergence_*.json

echo "| run | %Gmm N_ini | %Gmm N_des | %Gmm N_max | N_des - laboratory | compaction (s) | wall (s) |"
echo "|---|---|---|---|---|---|---|"
tail -n +2 "$out/convergence.csv" | tr -d '"' | awk -F, '
  function num(v) { return v ~ /^-?[0-9.eE+-]+$/ ? sprintf("%.2f", v) : v }
  { printf "| %s | %s | %s | %s | %s | %.0f | %.0f |\n", $1, num($2), num($3), num($4), num($5), $6, $7 }'
echo "outputs in $out" >&2
