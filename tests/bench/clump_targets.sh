#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Issue 3 targets, measured through the CLI on every test mesh (the shared real stones plus data/stones):
#   * the default generator to IoU 0.90 (at most 40 spheres) and to IoU 0.95 (at most 150): spheres, IoU,
#     Hausdorff / d_eq, generation seconds (metrics.seconds) and the process's CPU seconds (user + sys);
#   * default against edt at equal sphere counts: symmetric difference |mesh xor union| / |mesh|, computed
#     from the measured IoU and volume ratio as (1 + V_c/V) (1 - IoU) / (1 + IoU).
# One thread (OMP_NUM_THREADS=1, --threads 1). Writes a CSV (CSV=..., default clump_targets.csv in the
# working folder) and prints Markdown tables to stdout.
#
#   tests/bench/clump_targets.sh                       uses build/bin/clumpkit
#   BUILD_DIR=build-h1 tests/bench/clump_targets.sh    another build folder
#   COUNTS="10 20 40 80" MESHES="a.ply b.stl" ...      other equal-N counts / meshes
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${BUILD_DIR:-$repo/build}
[[ $build = /* ]] || build=$repo/$build
clumpkit=${CLUMPKIT:-$build/bin/clumpkit}
shared=${CLUMPKIT_SHARED_MESHES:-$repo/../shared/data/meshes}
counts=${COUNTS:-10 20 40}
csv=${CSV:-clump_targets.csv}
seed=${SEED:-1}
export OMP_NUM_THREADS=1

if [[ ! -x $clumpkit ]]; then
  echo "clump_targets.sh: $clumpkit not found or not executable (set BUILD_DIR or CLUMPKIT)" >&2
  exit 2
fi
command -v jq >/dev/null || { echo "clump_targets.sh: jq is required" >&2; exit 2; }

if [[ -z ${MESHES:-} ]]; then
  meshes=()
  for f in stone_AAA.ply stone_E22.ply stone_E34.ply stone_073ac15d.ply regolith_particle_1.obj \
    regolith_particle_2.obj regolith_particle_3.obj; do
    if [[ -f $shared/$f ]]; then meshes+=("$shared/$f"); else echo "clump_targets.sh: skipping absent $shared/$f" >&2; fi
  done
  for f in "$repo"/data/stones/*.stl "$repo"/data/stones/*.obj "$repo"/data/stones/*.ply; do
    [[ -f $f ]] && meshes+=("$f")
  done
else
  read -r -a meshes <<<"$MESHES"
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# run MESH METHOD TARGET_IOU MAX_SPHERES -> "faces n iou volume_ratio hausdorff/d_eq seconds cpu_seconds"
run() {
  local mesh=$1 method=$2 target=$3 cap=$4 out=$work/out.json
  rm -f "$out"
  if ! /usr/bin/time -f '%U %S' -o "$work/time" "$clumpkit" mesh2clump "$mesh" -o "$out" --method "$method" \
    --target-iou "$target" --max-spheres "$cap" --seed "$seed" --threads 1 >"$work/log" 2>&1; then
    echo "clump_targets.sh: clumpkit failed on $mesh ($method, $target, $cap):" >&2
    cat "$work/log" >&2
    echo "- 0 nan nan nan nan nan"
    return
  fi
  local faces cpu
  faces=$(sed -n 's/.* vertices, \([0-9]*\) faces.*/\1/p' "$work/log" | head -1)
  cpu=$(awk '{printf "%.3f", $1 + $2}' "$work/time")
  jq -r --arg faces "${faces:--}" --arg cpu "$cpu" \
    '"\($faces) \(.metrics.n_spheres) \(.metrics.iou) \(.metrics.volume_ratio) \(.metrics.hausdorff / .metrics.d_eq) \(.metrics.seconds) \($cpu)"' \
    "$out"
}

symdiff() { awk -v iou="$1" -v vr="$2" 'BEGIN { if (iou == "nan") print "nan"; else printf "%.5f", (1 + vr) * (1 - iou) / (1 + iou) }'; }

echo "kind,mesh,faces,method,target_iou,max_spheres,spheres,iou,volume_ratio,symdiff,hausdorff_deq,seconds,cpu_seconds" >"$csv"
targets_md=$work/targets.md
equal_md=$work/equal.md
: >"$targets_md"
: >"$equal_md"
wins=0
pairs=0
for mesh in "${meshes[@]}"; do
  name=$(basename "$mesh")
  row="| $name"
  met=""
  for tc in "0.90 40" "0.95 150"; do
    read -r target cap <<<"$tc"
    read -r faces n iou vr h secs cpu <<<"$(run "$mesh" default "$target" "$cap")"
    sd=$(symdiff "$iou" "$vr")
    echo "target,$name,$faces,default,$target,$cap,$n,$iou,$vr,$sd,$h,$secs,$cpu" >>"$csv"
    ok=$(awk -v i="$iou" -v t="$target" -v n="$n" -v c="$cap" 'BEGIN { print (i != "nan" && i >= t && n <= c) ? "yes" : "NO" }')
    [[ -z $met ]] && row="$row | $faces"
    row="$row | $n | $(printf '%.4f' "$iou") | $(printf '%.3f' "$h") | $(printf '%.2f' "$secs") | $(printf '%.2f' "$cpu") | $ok"
    met=1
  done
  echo "$row |" >>"$targets_md"
  for n_req in $counts; do
    read -r _ n_c iou_c vr_c _ s_c _ <<<"$(run "$mesh" default 0.999 "$n_req")"
    read -r _ n_e iou_e vr_e _ s_e _ <<<"$(run "$mesh" edt 0.999 "$n_req")"
    sd_c=$(symdiff "$iou_c" "$vr_c")
    sd_e=$(symdiff "$iou_e" "$vr_e")
    echo "equal,$name,$faces,default,0.999,$n_req,$n_c,$iou_c,$vr_c,$sd_c,,$s_c," >>"$csv"
    echo "equal,$name,$faces,edt,0.999,$n_req,$n_e,$iou_e,$vr_e,$sd_e,,$s_e," >>"$csv"
    better=$(awk -v a="$sd_c" -v b="$sd_e" -v na="$n_c" -v nb="$n_e" 'BEGIN { print (a != "nan" && b != "nan" && na == nb && a < b) ? "yes" : "NO" }')
    pairs=$((pairs + 1))
    [[ $better = yes ]] && wins=$((wins + 1))
    printf '| %s | %s | %s / %s | %.4f | %.4f | %.4f | %.4f | %s |\n' "$name" "$n_req" "$n_c" "$n_e" "$iou_c" "$iou_e" \
      "$sd_c" "$sd_e" "$better" >>"$equal_md"
  done
done

echo "### Targets: default generator, 1 thread"
echo
echo "| mesh | faces | N (IoU 0.90, <= 40) | IoU | H/d_eq | gen s | cpu s | met | N (IoU 0.95, <= 150) | IoU | H/d_eq | gen s | cpu s | met |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
cat "$targets_md"
echo
echo "### Equal sphere count: default vs edt (symdiff = |mesh xor union| / |mesh|, lower is better)"
echo
echo "| mesh | N | spheres default / edt | IoU default | IoU edt | symdiff default | symdiff edt | default better |"
echo "|---|---|---|---|---|---|---|---|"
cat "$equal_md"
echo
echo "default has the smaller symmetric difference in $wins of $pairs (mesh, N) pairs"
echo
echo "gen s = generation wall time reported by clumpkit (metrics.seconds: distance oracle, search, final"
echo "measurement); cpu s = user + sys CPU of the whole clumpkit process (load, checks, repair included)."
echo "CSV: $csv"
