#!/usr/bin/env bash
# The optional side-by-side benchmark of chronoscan::cloud against PCL, Open3D and CGAL
# from Debian (issue 4). Not part of scripts/run-tests.sh or .ci/run.
#
#   bash bench/peers/run.sh            # install (as root), build, generate, run, tabulate
#
# Environment: PEERS_BUILD_DIR (default <repo>/build-peers; data and outputs go under it),
# PEERS_REPS (3), PEERS_SKIP_INSTALL=1 (use what is installed), PEERS_MAX_LOAD (1.0) and
# PEERS_MAX_WAIT (300 s): before the timed runs, wait up to that long for the 1-minute load
# average to drop below that value (the load is recorded either way).
# Writes bench/peers/results.md (markdown table) and bench/peers/results.json.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${PEERS_BUILD_DIR:-$root/build-peers}
reps=${PEERS_REPS:-3}
max_load=${PEERS_MAX_LOAD:-1.0}
max_wait=${PEERS_MAX_WAIT:-300}
data=$build/data
out=$build/out
runs=$out/runs.jsonl
threads=2
say() { echo "[peers] $*" >&2; }

# ---- 1. peers from Debian ----------------------------------------------------------
pkgs=(libpcl-dev libopen3d-dev libcgal-dev libtbb-dev libeigen3-dev libnanoflann-dev
      libssl-dev cmake ninja-build g++ python3)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
if [[ ${#missing[@]} -gt 0 && -z ${PEERS_SKIP_INSTALL:-} ]]; then
  if [[ $(id -u) -eq 0 ]]; then
    say "installing ${missing[*]} (libpcl-dev alone pulls ~400 packages)"
    export DEBIAN_FRONTEND=noninteractive
    nice -n 19 apt-get install -y --no-install-recommends "${missing[@]}" ||
      { nice -n 19 apt-get update && nice -n 19 apt-get install -y --no-install-recommends "${missing[@]}"; } ||
      say "apt-get failed; continuing with the peers that are installed"
  else
    say "not root: not installing ${missing[*]}; continuing with what is installed"
  fi
fi

# ---- 2. build (chronoscan::cloud from this tree + the peer programs) -------------------
nice -n 19 cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >"$build.configure.log" 2>&1 ||
  { cat "$build.configure.log" >&2; exit 1; }
grep "chronoscan peers:" "$build.configure.log" >&2 || true
nice -n 19 cmake --build "$build" -j 2

# ---- 3. data ------------------------------------------------------------------------
bunny=${CHRONOSCAN_DATA_DIR:-$root/data/cache}/real/bunny00.off
[[ -f $bunny ]] || nice -n 19 bash "$root/data/fetch.sh"
mkdir -p "$data" "$out"
if [[ ! -f $data/.done ]]; then
  say "generating the test clouds in $data"
  nice -n 19 "$build/gen_scene" --out "$data" --bunny "$bunny" >&2
  touch "$data/.done"
fi

# ---- 4. runs ------------------------------------------------------------------------
export OMP_NUM_THREADS=$threads OMP_THREAD_LIMIT=$threads
have() { [[ -x $build/$1 ]]; }
: >"$runs"
note() { python3 -c 'import json,sys; print(json.dumps(dict(zip(sys.argv[1::2], sys.argv[2::2]))))' "$@" >>"$runs"; }

waited=0
while :; do
  load=$(cut -d' ' -f1 /proc/loadavg)
  if python3 -c "import sys; sys.exit(0 if float('$load') < float('$max_load') else 1)" ||
     ((waited >= max_wait)); then break; fi
  say "load average $load >= $max_load; waiting (${waited}s of ${max_wait}s)"
  sleep 15
  waited=$((waited + 15))
done
note kind load when before uptime "$(uptime)"

# timed LABEL GROUP DATASET TRUTHKIND TRUTH PROGRAM ARGS... : PEERS_REPS runs of the program
# (not niced), each JSON line recorded; then the last output is scored (niced).
timed() {
  local label=$1 group=$2 dataset=$3 tkind=$4 truth=$5 prog=$6
  shift 6
  if ! have "$prog"; then
    note kind missing label "$label" group "$group" dataset "$dataset" error "$prog not built (peer not found)"
    return 0
  fi
  local o r line
  o=$out/$(echo "$label" | tr " /=*+" "_____").ply
  for ((r = 1; r <= reps; r++)); do
    if line=$("$build/$prog" "$@" --out "$o" 2>"$out/err.txt"); then
      echo "{\"kind\":\"run\",\"label\":\"$label\",\"group\":\"$group\",\"dataset\":\"$dataset\",\"rep\":$r,\"run\":$line}" >>"$runs"
      say "$label rep $r: $line"
    else
      note kind failed label "$label" group "$group" dataset "$dataset" error "$(tail -c 300 "$out/err.txt")"
      say "$label failed: $(tail -c 300 "$out/err.txt")"
      return 0
    fi
  done
  local score
  if [[ $tkind == normals ]]; then
    score=$(nice -n 19 "$build/score" --what normals --out "$o" --truth "$truth")
  else
    score=$(nice -n 19 "$build/score" --what mesh --out "$o" "--$tkind" "$truth")
  fi
  echo "{\"kind\":\"score\",\"label\":\"$label\",\"score\":$score}" >>"$runs"
}

json_field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])["run"][sys.argv[2]])' "$1" "$2"; }

# Normals, k = 30: 1 M scene and the bunny scan.
for ds in scene_1m bunny_scan; do
  for t in ours peer_pcl peer_open3d peer_cgal; do
    timed "normals $ds ${t#peer_}" normals "$ds" normals "$data/${ds}_truth.ply" \
      "$t" --step normals --in "$data/$ds.ply" --k 30 --threads $threads
  done
  # CGAL's k counts the neighbours besides the point itself (k = 30 fits 31 points): k = 29
  # is the same neighbourhood as everybody else's k = 30.
  timed "normals $ds cgal_k29" normals "$ds" normals "$data/${ds}_truth.ply" \
    peer_cgal --step normals --in "$data/$ds.ply" --k 29 --threads $threads
done

# Orientation, k = 12, of the same scrambled PCA normals: 200 k scene and the bunny scan.
for ds in scene_200k bunny_scan; do
  for m in mst mst_vp vp; do
    timed "orient $ds ours $m" orient "$ds" normals "$data/${ds}_truth.ply" \
      ours --step orient --mode $m --in "$data/${ds}_orient_in.ply" --k 12 --threads $threads
  done
  # Hoppe's cost alone (the library's extra edge terms off), for comparison.
  timed "orient $ds ours mst_hoppe" orient "$ds" normals "$data/${ds}_truth.ply" \
    ours --step orient --mode mst --cross-edge-weight 0 --conflict-weight 0 \
    --in "$data/${ds}_orient_in.ply" --k 12 --threads $threads
  for t in peer_open3d peer_cgal; do
    timed "orient $ds ${t#peer_}" orient "$ds" normals "$data/${ds}_truth.ply" \
      "$t" --step orient --in "$data/${ds}_orient_in.ply" --k 12 --threads $threads
  done
done

# Meshing from the same oriented points + true normals at equal resolution: our voxel (rho,
# the library default, and rho / 2 for the bunny); PCL's cell made <= our voxel. PCL's
# distance-ignore is set to our cutoff rho + delta, and to rho + delta + sqrt(3) voxel (the
# farthest a visited cell's corner can be from a sample in our band), which avoids its holes.
mesh_row() {  # DATASET TRUTHKIND TRUTH FACTOR
  local ds=$1 tkind=$2 truth=$3 f=$4 first voxel cutoff
  local tag="$ds voxel=rho/$f"
  first=$("$build/ours" --step mesh --in "$data/${ds}_mesh_in.ply" --out "$out/probe.ply" --threads $threads)
  voxel=$(python3 -c "import json; print(json.loads('$first')['rho'] / $f)")
  cutoff=$(python3 -c "import json; print(json.loads('$first')['cutoff'])")
  timed "mesh $tag ours" "mesh" "$tag" "$tkind" "$truth" \
    ours --step mesh --in "$data/${ds}_mesh_in.ply" --voxel "$voxel" --threads $threads
  timed "mesh $tag pcl ignore=rho+delta" "mesh" "$tag" "$tkind" "$truth" \
    peer_pcl --step mesh --in "$data/${ds}_mesh_in.ply" --voxel "$voxel" --cutoff "$cutoff"
  timed "mesh $tag pcl ignore=rho+delta+sqrt3*voxel" "mesh" "$tag" "$tkind" "$truth" \
    peer_pcl --step mesh --in "$data/${ds}_mesh_in.ply" --voxel "$voxel" \
    --cutoff "$(python3 -c "print($cutoff + 3 ** 0.5 * $voxel)")"
}
mesh_row scene_200k truth-surface "$data/scene_surface.ply" 1
mesh_row bunny_scan truth-mesh "$data/bunny_truth_mesh.ply" 1
mesh_row bunny_scan truth-mesh "$data/bunny_truth_mesh.ply" 2

note kind load when after uptime "$(uptime)"

# ---- 5. table -----------------------------------------------------------------------
python3 "$here/tabulate.py" "$runs" "$here/results.md" "$here/results.json"
cat "$here/results.md"
