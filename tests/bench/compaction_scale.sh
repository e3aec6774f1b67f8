#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Issue 5 scale targets, measured through `clumpkit compact`:
#   * wall time against clump count (default 250 500 1000 2000) for a 100 mm mould of the stones >= 4.75 mm
#     of superpave-12.5, GYRATIONS gyrations each (default 5): it must grow linearly;
#   * from the cost per time step, the estimate for 100 gyrations (period 0.01 s, the default) of the
#     ~1,000-clump 100 mm specimen (target < 10 min on 2 cores) and, with BIG=1, a short run of a 150 mm
#     mould of the stones >= 2.36 mm (BIG_COUNT clumps, default 2000: the smallest stones set the time step
#     as in the full specimen) extrapolated linearly to the 15,000-clump specimen (target < 2 h).
# The compaction stage is timed in its two parts (summary.json stage_wall_time_s.seat and .gyrations, with
# their steps): the seat (a quarter-gyration load ramp, then the hold until the platen carries the load) and
# GYRATIONS gyrations; library conversion and settling are reported apart. In the fixed 100 mm mould the
# specimen's height grows with the stone count, and with it the platen's travel onto it: the seat's steps
# grow with the count, the gyrations' do not, so linearity is judged on the cost per step. Wall time depends
# on the load of the machine (noted per run); processor time (all threads) is given too.
# Knobs that shorten a measurement without changing the cost of a step: PERIOD (s per gyration, default
# 0.01, the mixture default), SETTLE_S (longest settling, default 0.5), TIME_STEP (s, default "auto").
# The estimates always use the default period and both the run's step and the "auto" one (summary
# time_step_safety, 0.5 by default, x stable_time_step_s; or AUTO_STEP=s for a clumpkit that does not report
# them).
# Shapes are converted once (first run) and the cache is copied to the later runs; CACHE=DIR seeds it.
#
#   tests/bench/compaction_scale.sh                          uses build/bin/clumpkit, data/stones, 2 threads
#   BUILD_DIR=build-h4 SHAPES=spheres tests/bench/compaction_scale.sh
#   COUNTS="250 500" GYRATIONS=2 PERIOD=0.005 TIME_STEP=2e-6 THREADS=1 BIG=1 OUT=/tmp/scale ...
# Prints a Markdown table to stdout and writes OUT/compaction_scale.csv.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${BUILD_DIR:-$repo/build}
[[ $build = /* ]] || build=$repo/$build
clumpkit=${CLUMPKIT:-$build/bin/clumpkit}
counts=${COUNTS:-250 500 1000 2000}
gyrations=${GYRATIONS:-5}
default_period=0.01  # the mixture default of procedure.period_s, used by the 100-gyration estimates
period=${PERIOD:-$default_period}
settle_s=${SETTLE_S:-0.5}
time_step=${TIME_STEP:-auto}
threads=${THREADS:-2}
shapes=${SHAPES:-$repo/data/stones}
out=${OUT:-compaction_scale}
big=${BIG:-0}
big_count=${BIG_COUNT:-2000}
seed=${SEED:-1}

if [[ ! -x $clumpkit ]]; then
  echo "compaction_scale.sh: $clumpkit not found or not executable (set BUILD_DIR or CLUMPKIT)" >&2
  exit 2
fi
command -v jq >/dev/null || { echo "compaction_scale.sh: jq is required" >&2; exit 2; }
[[ $shapes = spheres || $shapes = /* ]] || shapes=$repo/$shapes
mkdir -p "$out"
out=$(cd "$out" && pwd)
if [[ -n ${CACHE:-} && ! -d $out/cache_4.75 ]]; then cp -r "$CACHE" "$out/cache_4.75"; fi
[[ $time_step = auto ]] && ts_json='"auto"' || ts_json=$time_step

# mixture NAME DIAMETER_MM CUTOFF_MM MASS_G: writes OUT/NAME.json.
mixture() {
  local name=$1 diameter=$2 cutoff=$3 mass=$4
  jq -n --arg shapes "$shapes" --argjson d "$diameter" --argjson cut "$cutoff" --argjson mass "$mass" \
    --argjson gyr "$gyrations" --argjson period "$period" --argjson settle "$settle_s" \
    --argjson dt "$ts_json" --argjson seed "$seed" '{
    gradation: {preset: "superpave-12.5"}, shapes: $shapes, cutoff_mm: $cut,
    mould: {diameter_mm: $d}, specimen: {mass_g: $mass},
    stone: {density: 2650, contact: "linear", normal_stiffness: 2e5, tangential_stiffness: 1e5,
            friction: 0.5, restitution: 0.3, local_damping: 0.3},
    mastic: {model: "none"},
    procedure: {type: "gyratory", gyrations: $gyr, pressure_kpa: 600, angle_deg: 1.25, period_s: $period,
                n_ini: 1, n_des: $gyr, n_max: $gyr},
    volumetrics: {gmm: 2.45}, time_step: $dt,
    settle: {kinetic_energy_per_stone: 1e-7, max_s: $settle},
    output: {vtu: false}, seed: $seed}' >"$out/$name.json"
}

csv=$out/compaction_scale.csv
cols="run,mould_mm,cutoff_mm,stones,spheres,final_height_mm,time_step_s,auto_time_step_s,library_s,settle_s"
cols+=",settle_steps,seat_s,seat_cpu_s,seat_steps,gyrations_s,gyrations_cpu_s,gyration_steps,us_per_step"
cols+=",us_per_sphere_step_cpu,seat_us_per_sphere_step_cpu,est100_wall_s,est100_auto_wall_s,est100_cpu_s"
cols+=",est100_auto_cpu_s,load_before,load_after"
echo "$cols" >"$csv"

# run NAME DIAMETER CUTOFF MASS: one compaction, one CSV row; echoes the stone count.
run() {
  local name=$1 diameter=$2 cutoff=$3 mass=$4
  mixture "$name" "$diameter" "$cutoff" "$mass"
  rm -rf "$out/$name"
  mkdir -p "$out/$name"
  # Reuse converted shapes of an earlier run with the same cut-off (same fidelity levels).
  if [[ -d $out/cache_$cutoff ]]; then cp -r "$out/cache_$cutoff" "$out/$name/shape_cache"; fi
  local load_before load_after
  load_before=$(cut -d' ' -f1 /proc/loadavg)
  "$clumpkit" compact "$out/$name.json" -o "$out/$name" --threads "$threads" >"$out/$name.log" 2>&1 || {
    echo "compaction_scale.sh: $name failed, see $out/$name.log" >&2
    exit 1
  }
  load_after=$(cut -d' ' -f1 /proc/loadavg)
  [[ -d $out/cache_$cutoff || ! -d $out/$name/shape_cache ]] || cp -r "$out/$name/shape_cache" "$out/cache_$cutoff"
  # The compaction stage in its two parts, with their steps (summary.json steps): the seat (a quarter-
  # gyration load ramp, then the hold until the platen carries the load: its steps grow with the height of
  # the specimen) and the GYRATIONS gyrations (a fixed number of steps). Per-step costs are the gyrations'.
  jq -r --arg name "$name" --argjson d "$diameter" --argjson cut "$cutoff" \
    --argjson p100 "$default_period" --arg lb "$load_before" --arg la "$load_after" --arg auto_env "${AUTO_STEP:-0}" '
    .time_step_s as $dt | (.time_step_safety // 0.2) as $safety
    | ($safety * (.stable_time_step_s // ($auto_env | tonumber / $safety))) as $auto
    | .steps.gyrations as $steps | .stage_wall_time_s.gyrations as $gw | .stage_cpu_time_s.gyrations as $gc
    | ($gw / $steps) as $wall | ($gc / $steps) as $cpu
    # 100 gyrations of the default period: the seat as measured, then 100 x the steps of one gyration.
    | (100 * $p100 / $dt) as $n100 | (100 * $p100 / $auto) as $n100auto
    | [$name, $d, $cut, .stones, .spheres, .final_height_mm, $dt, $auto, .stage_wall_time_s.preparation,
       .stage_wall_time_s.settle, .steps.settle, .stage_wall_time_s.seat, .stage_cpu_time_s.seat, .steps.seat,
       $gw, $gc, $steps, ($wall * 1e6), ($cpu / .spheres * 1e6),
       (.stage_cpu_time_s.seat / .steps.seat / .spheres * 1e6),
       (.stage_wall_time_s.seat + $n100 * $wall), (.stage_wall_time_s.seat * $dt / $auto + $n100auto * $wall),
       (.stage_cpu_time_s.seat + $n100 * $cpu), (.stage_cpu_time_s.seat * $dt / $auto + $n100auto * $cpu),
       $lb, $la] | @csv' \
    "$out/$name/summary.json" | tr -d '"' >>"$csv"
  jq -r .stones "$out/$name/summary.json"
}

# Grams per stone of this gradation and library, from a first run at a guess (about 1.1 g for >= 4.75 mm
# of data/stones), so that later runs hit their clump counts.
first=${counts%% *}
stones=$(run "n$first" 100 4.75 "$(echo "$first * 1.1" | bc -l)")
g_per_stone=$(jq -r '.stone_mass_g / .stones' "$out/n$first/summary.json")
if ((stones < first * 9 / 10 || stones > first * 11 / 10)); then
  sed -i '$d' "$csv"
  run "n$first" 100 4.75 "$(echo "$first * $g_per_stone" | bc -l)" >/dev/null
fi
for n in $counts; do
  [[ $n = "$first" ]] && continue
  run "n$n" 100 4.75 "$(echo "$n * $g_per_stone" | bc -l)" >/dev/null
done
if [[ $big = 1 ]]; then
  # Grams per stone >= 2.36 mm: the same first-run calibration in the 150 mm mould.
  stones=$(run big 150 2.36 "$(echo "$big_count * 0.4" | bc -l)")
  g_big=$(jq -r '.stone_mass_g / .stones' "$out/big/summary.json")
  if ((stones < big_count * 8 / 10 || stones > big_count * 12 / 10)); then
    sed -i '$d' "$csv"
    run big 150 2.36 "$(echo "$big_count * $g_big" | bc -l)" >/dev/null
  fi
fi

echo "Shapes: $shapes; $gyrations gyrations of $period s; time step $time_step; --threads $threads;" \
  "$(nproc) cores. Estimates: 100 gyrations of $default_period s."
echo
echo "| run | mould (mm) | cut-off (mm) | stones | spheres | final height (mm) | time step (s) | library (s) | settle (s) | seat (s) | seat steps | gyrations (s) | gyration steps | gyrations: wall us/step | gyrations: CPU ns per sphere-step | seat: CPU ns per sphere-step | 100 gyr. wall, this step (min) | 100 gyr. wall, auto step (min) | load before/after |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
tail -n +2 "$csv" | awk -F, '{printf "| %s | %s | %s | %s | %s | %.1f | %.3g | %.1f | %.1f | %.1f | %d | %.1f | %d | %.0f | %.1f | %.1f | %.1f | %.1f | %s / %s |\n",
  $1, $2, $3, $4, $5, $6, $7, $9, $10, $12, $14, $15, $17, $18, $19 * 1e3, $20 * 1e3, $21 / 60, $22 / 60, $25, $26}'
echo
# Linearity: processor time per gyration step against stones (100 mm runs), and the CPU estimates for 100
# gyrations of the default period at the run's step and at "auto" (1 thread; 2 threads at best halve them).
awk -F, 'NR > 1 && $2 == 100 { n++; x += $4; y += $16 / $17; xx += $4 * $4; xy += $4 * $16 / $17;
    printf "  %d stones, %d spheres, %.1f mm: %.1f CPU ns per sphere-step in the gyrations, %.1f in the seat (%d steps); 100 gyrations: %.1f CPU min (this step), %.1f (auto)\n",
      $4, $5, $6, $19 * 1e3, $20 * 1e3, $14, $23 / 60, $24 / 60 }
  END {
    if (n < 2) exit;
    b = (n * xy - x * y) / (n * xx - x * x); a = (y - b * x) / n;
    printf "Fit (100 mm runs, gyrations): CPU s/step = %.4g + %.4g x stones\n", a, b;
  }' "$csv"
awk -F, 'NR > 1 && $1 == "big" {
    printf "150 mm, >= 2.36 mm, %d stones: 100 gyrations x 15,000 / %d: %.2f CPU h (this step), %.2f (auto)\n",
      $4, $4, $23 / 3600 * 15000 / $4, $24 / 3600 * 15000 / $4 }' "$csv"
