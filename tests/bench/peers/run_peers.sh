#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Peer benchmark: the same clump scene in LAMMPS (fix rigid/small), LIGGGHTS (fix multisphere), Yade (clumps)
# and clumpkit, timed side by side. See tests/bench/peers/README.md.
#
#   tests/bench/peers/run_peers.sh [options]
#     --sizes "1000 4000"     clump counts (default 1000 4000)
#     --variants "falling bed"
#     --codes "lammps liggghts yade clumpkit"   (also clumpkit-auto: clumpkit with its automatic skin)
#     --threads "1 2"         1 = serial; 2 = mpirun -np 2 (LAMMPS, LIGGGHTS), -j2 (Yade), --threads 2 (clumpkit)
#     --steps 20000           default step count; per-code overrides by environment, most specific first:
#                             STEPS_<code>_<variant>_<N>, STEPS_<code>_<variant>, STEPS_<code>
#                             (e.g. STEPS_yade_bed=2000); sphere-steps/s stays comparable
#     --reps 2                repetitions of every timed run
#     --quick                 smoke test: N = 100, 2,000 steps, 1 repetition
#     --no-install            do not apt-get missing packages
#     --passive-wait          idle OpenMP threads and MPI ranks sleep instead of spinning (OMP_WAIT_POLICY=passive
#                             for Yade and clumpkit, OpenMPI mpi_yield_when_idle 1): on a machine shared with
#                             other jobs, spinning barriers made 2-thread runs 5-50x slower than 1 thread
#     --first-rep K           number the repetitions from K (to add repetitions in a later invocation)
#     --report [RUN|all]  only print the table from results.csv (all runs, or one) and exit
# Output: one table on stdout; every run in $OUT/results.csv (default build/bench/peers/), run folders under
# $OUT/runs/, generated scenes under $OUT/scenes/, dense beds cached as $OUT/beds/bed_N<N>.json.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../../.." && pwd)
OUT=${OUT:-$ROOT/build/bench/peers}
CLUMPKIT=${CLUMPKIT:-$ROOT/build/bin/clumpkit}
# Round trip of a cache line between the first two CPUs (tests/bench/core_latency.cpp), taken before every
# run: on a VM the host moves the vCPUs between dies, and a 2-thread figure depends on where they sat.
CORE_LATENCY=${CORE_LATENCY:-$(dirname "$CLUMPKIT")/core_latency}
MAKE="python3 $HERE/make_scene.py"
SEED=${SEED:-20261213}

SIZES="1000 4000"
VARIANTS="falling bed"
CODES="lammps liggghts yade clumpkit clumpkit-auto"
THREADS="1 2"
STEPS=20000
REPS=2
INSTALL=1
PASSIVE=0
FIRST_REP=1
REPORT=""
while [ $# -gt 0 ]; do
  case "$1" in
    --sizes) SIZES=$2; shift 2 ;;
    --variants) VARIANTS=$2; shift 2 ;;
    --codes) CODES=$2; shift 2 ;;
    --threads) THREADS=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --reps) REPS=$2; shift 2 ;;
    --quick) SIZES=100; STEPS=2000; REPS=1; shift ;;
    --no-install) INSTALL=0; shift ;;
    --passive-wait) PASSIVE=1; shift ;;
    --first-rep) FIRST_REP=$2; shift 2 ;;
    --report) REPORT=all; if [ $# -ge 2 ]; then REPORT=$2; shift; fi; shift ;;
    -h | --help) awk 'NR > 2 && !/^#/ {exit} NR > 2 {sub(/^# ?/, ""); print}' "$0"; exit 0 ;;
    *) echo "run_peers.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

# ---------------------------------------------------------------------------------------------- install
need=()
command -v lmp > /dev/null || need+=(lammps)
command -v liggghts > /dev/null || need+=(liggghts)
command -v yade > /dev/null || need+=(yade)
[ -x /usr/bin/time ] || need+=(time)
command -v mpirun > /dev/null || need+=(openmpi-bin)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$INSTALL" = 1 ]; then
    echo "installing ${need[*]} (apt-get)" >&2
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO=sudo
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" > /dev/null
  else
    echo "run_peers.sh: missing ${need[*]} and --no-install given" >&2
    exit 2
  fi
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none

version() {
  case "$1" in
    lammps) echo "lammps $(dpkg-query -W -f='${Version}' lammps 2> /dev/null)" ;;
    liggghts) echo "liggghts $(dpkg-query -W -f='${Version}' liggghts 2> /dev/null)" ;;
    yade) echo "yade $(dpkg-query -W -f='${Version}' yade 2> /dev/null)" ;;
    clumpkit | clumpkit-auto) echo "clumpkit $(git -C "$ROOT" rev-parse --short HEAD 2> /dev/null || echo unknown)" ;;
  esac
}
convention() {
  case "$1" in
    lammps) echo "sum of spheres (rigid/small)" ;;
    liggghts) echo "union (given to particletemplate)" ;;
    yade) echo "sum of spheres (Yade default)" ;;
    clumpkit | clumpkit-auto) echo "union (given inline)" ;;
  esac
}

clumpkit_ready() {
  [ -x "$CLUMPKIT" ] && "$CLUMPKIT" run --help > /dev/null 2>&1
}

steps_for() { # code variant n (a code's "-" reads as "_": STEPS_clumpkit_auto)
  local v code=${1//-/_}
  for v in "STEPS_${code}_$2_$3" "STEPS_${code}_$2" "STEPS_${code}"; do
    if [ -n "${!v:-}" ]; then
      echo "${!v}"
      return
    fi
  done
  echo "$STEPS"
}

mkdir -p "$OUT/scenes" "$OUT/beds" "$OUT/runs"
CSV=$OUT/results.csv
if [ ! -f "$CSV" ]; then
  echo "run,date,code,version,variant,clumps,spheres,threads,parallel,steps,rep,loop_s,wall_s,sphere_steps_per_s,peak_rss_mb,contacts_sphere_sphere,contacts_sphere_wall,mass_convention,status,cpu_s,load1,loop_cpu_share,sphere_steps_per_cpu_s,core_round_trip_ns" > "$CSV"
elif ! head -1 "$CSV" | grep -q core_round_trip_ns; then
  sed -i '1s/$/,core_round_trip_ns/' "$CSV"  # a results file from before the column: its rows leave it empty
fi
core_round_trip() { # ns, or empty without the probe or a second CPU
  [ -x "$CORE_LATENCY" ] && [ "$(nproc)" -ge 2 ] && "$CORE_LATENCY" 50000 2> /dev/null || true
}
RUN_ID=$(date +%Y%m%dT%H%M%S)

# ---------------------------------------------------------------------------------------------- scenes
state_file() { # variant n -> path of the state JSON (builds it, and the dense bed, if needed)
  local variant=$1 n=$2
  local falling=$OUT/scenes/falling_N$n.json
  [ -f "$falling" ] || $MAKE state --n "$n" --seed "$SEED" -o "$falling" >&2
  if [ "$variant" = falling ]; then
    echo "$falling"
    return
  fi
  local bed=$OUT/beds/bed_N$n.json
  # beds of 4,000, 9,000, 16,000 ... clumps tile the settled bed of 1,000 (k x k copies; same templates,
  # boxes of exactly k times the width): settling 24,000 spheres would cost far more than the benchmark
  local k
  k=$(python3 -c "import math; k = math.isqrt($n // 1000); print(k if k > 1 and k * k * 1000 == $n else 0)")
  if [ ! -f "$bed" ] && [ "$k" != 0 ]; then
    local base
    base=$(state_file bed 1000)
    $MAKE tile --bed "$base" --times "$k" -o "$bed" >&2
  fi
  if [ ! -f "$bed" ]; then
    local dir=$OUT/scenes/settle_N$n
    rm -rf "$dir"
    $MAKE write --state "$falling" --settle -o "$dir" >&2
    # SETTLE_NP=2 settles on two MPI ranks; serial by default, since busy-waiting ranks crawl on a shared machine
    local np=${SETTLE_NP:-1}
    echo "settling the dense bed for N=$n in LAMMPS (damped, mpirun -np $np) ..." >&2
    (cd "$dir/lammps" && mpirun -np "$np" lmp -in in.lmp -log log.lammps > out.txt 2>&1) ||
      { echo "run_peers.sh: settling run failed, see $dir/lammps/out.txt" >&2; exit 1; }
    $MAKE bed --state "$falling" --lammps-dump "$dir/lammps/final.dump" -o "$bed" >&2
  fi
  echo "$bed"
}

scene_dir() { # state steps -> folder with every code's input
  local state=$1 steps=$2
  local dir=$OUT/scenes/$(basename "$state" .json)_S$steps
  if [ ! -f "$dir/.done" ] || [ "$state" -nt "$dir/.done" ] || [ "$HERE/make_scene.py" -nt "$dir/.done" ]; then
    rm -rf "$dir"
    $MAKE write --state "$state" --steps "$steps" -o "$dir" >&2
    touch "$dir/.done"
  fi
  echo "$dir"
}

# ---------------------------------------------------------------------------------------------- one run
run_one() { # code variant n threads rep
  local code=$1 variant=$2 n=$3 threads=$4 rep=$5
  local steps state sdir rdir status=ok loop="" wall rss ss="" sw="" parallel cmd
  steps=$(steps_for "$code" "$variant" "$n")
  state=$(state_file "$variant" "$n")
  sdir=$(scene_dir "$state" "$steps")
  rdir=$OUT/runs/${variant}_N$n/${code}_t${threads}_r$rep
  rm -rf "$rdir"
  mkdir -p "$rdir"
  local src=$code
  [ "$code" = clumpkit-auto ] && src=clumpkit
  for f in "$sdir/$src"/*; do ln -s "$f" "$rdir/"; done
  if [ "$code" = clumpkit-auto ]; then # the same scene with libdem's automatic skin
    rm "$rdir/scene.json"
    python3 -c "import json, sys; d = json.load(open(sys.argv[1])); d.pop('verlet_skin', None); json.dump(d, open(sys.argv[2], 'w'))" \
      "$sdir/clumpkit/scene.json" "$rdir/scene.json"
  fi
  local spheres
  spheres=$(grep -c . "$sdir/yade/spheres.txt")
  local timev=(/usr/bin/time -v -o)
  case "$code" in
    lammps | liggghts)
      local exe=lmp input=in.lmp
      [ "$code" = liggghts ] && exe=liggghts input=in.liggghts
      if [ "$threads" = 1 ]; then
        parallel=serial
        cmd=("${timev[@]}" time.0.txt "$exe" -in "$input" -log log.txt)
      else
        parallel="mpirun -np $threads"
        local mca=()
        if [ "$PASSIVE" = 1 ]; then
          mca=(--mca mpi_yield_when_idle 1)
          parallel="$parallel yield"
        fi
        cmd=(mpirun -np "$threads" "${mca[@]}" sh -c "/usr/bin/time -v -o time.\$OMPI_COMM_WORLD_RANK.txt $exe -in $input -log log.txt")
      fi
      ;;
    yade)
      parallel="-j$threads (OpenMP)"
      [ "$PASSIVE" = 1 ] && parallel="$parallel passive"
      cmd=("${timev[@]}" time.0.txt yade -j"$threads" -n -x scene.py)
      ;;
    clumpkit | clumpkit-auto)
      parallel="--threads $threads"
      if ! clumpkit_ready; then
        echo "clumpkit: not built ($CLUMPKIT run unavailable)"
        echo "$RUN_ID,$(date -Is),clumpkit,,$variant,$n,$spheres,$threads,$parallel,$steps,$rep,,,,,,,$(convention clumpkit),not built,,,,," >> "$CSV"
        return
      fi
      [ "$PASSIVE" = 1 ] && parallel="$parallel passive"
      cmd=("${timev[@]}" time.0.txt "$CLUMPKIT" run scene.json -o out --threads "$threads")
      ;;
  esac
  local t0 t1 round_trip
  round_trip=$(core_round_trip)
  t0=$(date +%s.%N)
  local wait_env=()
  [ "$PASSIVE" = 1 ] && wait_env=(OMP_WAIT_POLICY=passive)
  (cd "$rdir" && env "${wait_env[@]}" "${cmd[@]}" > out.txt 2>&1) || status=failed
  t1=$(date +%s.%N)
  wall=$(python3 -c "print(f'{$t1 - $t0:.3f}')")
  case "$code" in
    lammps | liggghts) loop=$(grep -h 'Loop time of' "$rdir/out.txt" | tail -1 | awk '{print $4}') ;;
    yade) loop=$(grep -h YADE_LOOP_TIME "$rdir/out.txt" | awk '{print $2}') ;;
    clumpkit | clumpkit-auto) # its own "ran N steps in T s" line (the step loop); else the whole process
      loop=$(sed -n 's/^ran [0-9]* steps in \([0-9.eE+-]*\) s.*/\1/p' "$rdir/out.txt" | tail -1)
      [ -n "$loop" ] || loop=$wall
      ;;
  esac
  [ -n "$loop" ] || status=failed
  rss=$(cat "$rdir"/time.*.txt 2> /dev/null | awk -F': ' '/Maximum resident set size/ {s += $2} END {printf "%.1f", s / 1024}')
  # CPU seconds of all processes (user + system): with other jobs on the machine, cpu_s / (wall_s x threads)
  # well below 1 means the run was starved and its rate understates the code
  local cpu load1
  cpu=$(cat "$rdir"/time.*.txt 2> /dev/null | awk -F': ' '/(User|System) time \(seconds\)/ {s += $2} END {printf "%.2f", s}')
  load1=$(cut -d' ' -f1 /proc/loadavg)
  if [ "$status" = ok ]; then
    local counted
    case "$code" in
      lammps) counted=$($MAKE count --state "$state" --code lammps --final "$rdir/final.dump") ;;
      liggghts)
        $MAKE ligmap --state "$state" --dump "$rdir/inserted.dump" -o "$rdir/map.txt" > /dev/null
        counted=$($MAKE count --state "$state" --code liggghts --final "$rdir/final.dump" --map "$rdir/map.txt")
        ;;
      yade) counted=$($MAKE count --state "$state" --code yade --final "$rdir/final.txt") ;;
      clumpkit | clumpkit-auto) counted=$($MAKE count --state "$state" --code clumpkit --final "$rdir/out/trajectory.csv") ;;
    esac || counted=""
    read -r ss sw <<< "$counted" || true
  fi
  # Share of the loop's wall time that the code had on its CPUs: LAMMPS prints it ("% CPU use"), the Yade
  # script measures process time around O.run; LIGGGHTS and clumpkit get the whole process's share (setup
  # included: a fair estimate only when the loop is most of the run). The CPU rate = rate / share is what the
  # code does per CPU second; on a machine shared with other jobs it is the comparable figure, the wall rate
  # is not (and at shares well below 1 the CPU rate is rough too: caches are shared with the other jobs).
  local share=""
  case "$code" in
    lammps) share=$(grep -h '% CPU use with' "$rdir/out.txt" | tail -1 | awk '{sub(/%/, "", $1); print $1 / 100}') ;;
    yade) share=$(grep -h YADE_LOOP_TIME "$rdir/out.txt" | awk -v t="$threads" '$8 != "" && $2 > 0 {print $8 / ($2 * t)}') ;;
  esac
  if [ -z "$share" ] && [ -n "$cpu" ]; then
    share=$(python3 -c "print(f'{$cpu / ($wall * $threads):.4f}')")
  fi
  share=$(python3 -c "s = '$share'; print(f'{min(1.0, float(s)):.4f}' if s and float(s) > 0 else '')")
  local rate="" crate=""
  [ -n "$loop" ] && rate=$(python3 -c "print(f'{$spheres * $steps / $loop:.4g}')")
  [ -n "$rate" ] && [ -n "$share" ] && crate=$(python3 -c "print(f'{$rate / $share:.4g}')")
  echo "$RUN_ID,$(date -Is),$code,$(version "$code"),$variant,$n,$spheres,$threads,$parallel,$steps,$rep,$loop,$wall,$rate,$rss,$ss,$sw,$(convention "$code"),$status,$cpu,$load1,$share,$crate,$round_trip" >> "$CSV"
  printf '%-8s N=%-5s %-9s t=%s steps=%-6s loop %8ss  %9s sphere-steps/s (%s per CPU s, share %s)  %7s MB  contacts %s+%s  load %s  CPU round trip %s ns  %s\n' \
    "$variant" "$n" "$code" "$threads" "$steps" "${loop:--}" "${rate:--}" "${crate:--}" "${share:--}" "${rss:--}" "${ss:--}" "${sw:--}" "$load1" "${round_trip:--}" "$status" >&2
}

# ---------------------------------------------------------------------------------------------- table
print_table() { # [run]: best repetition per (variant, N, code, threads) from results.csv
  echo "Peer benchmark table ($CSV${1:+, run $1}); $(nproc) cores; M = 1e6 sphere-steps/s, best of the"
  echo "repetitions (range in brackets); loop = the code's own step-loop timer; share = CPU time / (loop time x"
  echo "threads); M/CPU s = M / share (the comparable figure when other jobs share the machine); mass = clump"
  echo "mass convention; load = 1-minute load average at the end of the run; rt = round trip of a cache line"
  echo "between the first two CPUs just before the run, ns (core_latency: ~90-170 on one die, ~280-440 across)"
  python3 - "$CSV" "${1:-}" << 'EOF'
import csv, sys
groups = {}
for row in csv.DictReader(open(sys.argv[1])):
    # The run id is the first column, whatever an older file named it.
    if sys.argv[2] and next(iter(row.values())) != sys.argv[2]:
        continue
    key = (row["variant"], int(row["clumps"]), row["code"], int(row["threads"]))
    groups.setdefault(key, []).append(row)
conv = {"lammps": "sum", "liggghts": "union", "yade": "sum", "clumpkit": "union", "clumpkit-auto": "union"}
print(f"{'variant':8} {'N':>5} {'spheres':>7} {'code':13} {'thr':>3} {'steps':>6} {'loop s':>8} {'wall s':>8} "
      f"{'M sph-st/s':>17} {'share':>5} {'M/CPU s':>8} {'peak MB':>8} {'ss+sw contacts':>15} {'mass':5} "
      f"{'load':>5} {'rt':>4} {'reps':>4} status")
for key in sorted(groups, key=lambda k: (k[0] != "falling", k[1], k[2], k[3])):
    rows = groups[key]
    ok = [r for r in rows if r["status"] == "ok" and r["sphere_steps_per_s"]]
    if not ok:
        r = rows[-1]
        print(f"{key[0]:8} {key[1]:>5} {r['spheres']:>7} {key[2]:13} {key[3]:>3} {r['steps']:>6} {'-':>8} {'-':>8} "
              f"{'-':>17} {'-':>5} {'-':>8} {'-':>8} {'-':>15} {conv.get(key[2], '?'):5} {'-':>5} {'-':>4} {len(rows):>4} "
              f"{r['status']}")
        continue
    rates = [float(r["sphere_steps_per_s"]) for r in ok]
    b = max(ok, key=lambda r: float(r["sphere_steps_per_s"]))
    rate = f"{max(rates) / 1e6:.2f}" + (f" ({min(rates) / 1e6:.2f}-{max(rates) / 1e6:.2f})" if len(ok) > 1 else "")
    contacts = f"{b['contacts_sphere_sphere'] or '-'}+{b['contacts_sphere_wall'] or '-'}"
    share = b.get("loop_cpu_share") or ""
    share = f"{float(share):.2f}" if share else "-"
    crate = b.get("sphere_steps_per_cpu_s") or ""
    crate = f"{float(crate) / 1e6:.2f}" if crate else "-"
    load = b.get("load1") or "-"
    rt = b.get("core_round_trip_ns") or "-"
    print(f"{key[0]:8} {key[1]:>5} {b['spheres']:>7} {key[2]:13} {key[3]:>3} {b['steps']:>6} "
          f"{float(b['loop_s']):>8.2f} {float(b['wall_s']):>8.2f} {rate:>17} {share:>5} {crate:>8} "
          f"{b['peak_rss_mb']:>8} {contacts:>15} {conv.get(key[2], '?'):5} {load:>5} {rt:>4} {len(rows):>4} ok")
EOF
}

# ---------------------------------------------------------------------------------------------- main
if [ -n "$REPORT" ]; then
  [ "$REPORT" = all ] && REPORT=""
  print_table "$REPORT"
  exit 0
fi
echo "peer benchmark $(date -Is) on $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
for variant in $VARIANTS; do
  for n in $SIZES; do
    state_file "$variant" "$n" > /dev/null
    for rep in $(seq "$FIRST_REP" $((FIRST_REP + REPS - 1))); do
      for threads in $THREADS; do
        for code in $CODES; do
          run_one "$code" "$variant" "$n" "$threads" "$rep"
        done
      done
    done
  done
done

echo
print_table "$RUN_ID"
echo "results appended to $CSV (run $RUN_ID)"
