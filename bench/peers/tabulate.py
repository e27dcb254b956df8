#!/usr/bin/env python3
"""Turns bench/peers/run.sh's runs.jsonl into results.md (markdown) and results.json.

usage: tabulate.py RUNS.jsonl RESULTS.md RESULTS.json
"""
import json
import statistics
import sys

runs_path, md_path, json_path = sys.argv[1:4]
rows = {}  # label -> dict
order = []
loads = []
for line in open(runs_path):
    line = line.strip()
    if not line:
        continue
    r = json.loads(line)
    kind = r.get("kind")
    if kind == "load":
        loads.append(r)
        continue
    label = r["label"]
    if label not in rows:
        rows[label] = {"label": label, "runs": []}
        order.append(label)
    row = rows[label]
    for k in ("group", "dataset"):
        if k in r:
            row[k] = r[k]
    if kind == "run":
        row["runs"].append(r["run"])
    elif kind == "score":
        row["score"] = r["score"]
    else:  # missing / failed
        row["error"] = r.get("error", kind)

for row in rows.values():
    secs = [x["seconds"] for x in row["runs"]]
    if secs:
        row["median_s"] = statistics.median(secs)
        row["min_s"], row["max_s"] = min(secs), max(secs)
        row["last"] = row["runs"][-1]


def tool_of(label):
    return label.split()[2] if label.startswith(("normals", "orient")) else " ".join(label.split()[3:])


def fmt_s(row):
    if "median_s" not in row:
        return "—"
    return f"{row['median_s']:.3f} ({row['min_s']:.3f}–{row['max_s']:.3f})"


def err_cell(row):
    return f"**{row['error'].strip()[:120]}**" if "error" in row else ""


def ratio(ours, peer):
    if ours is None or "median_s" not in ours or "median_s" not in peer:
        return "—", "—"
    r = ours["median_s"] / peer["median_s"]
    return f"{r:.3f}", f"{1 / r:.2f}×"


md = ["# chronoscan::cloud vs PCL, Open3D, CGAL (bench/peers/run.sh)", ""]
for l in loads:
    md.append(f"- load {l['when']} the timed runs: `{l['uptime'].strip()}`")
md += ["- 2 threads for everyone (OMP_NUM_THREADS=2, NormalEstimationOMP(2), TBB "
       "global_control(2), chronoscan threads=2); PCL MarchingCubes and CGAL "
       "mst_orient_normals are single-threaded.",
       "- time: median wall seconds of the measured call only (min–max over the repetitions); "
       "ours/peer = our median / the peer's (< 1: we are faster); speed-up = peer / ours.", ""]

# Normals
md += ["## Normals (k = 30, kd-tree build included)", "",
       "k = 30 points including the sample for ours, PCL and Open3D; CGAL's k = 30 fits 31 "
       "points (its k excludes the sample), `cgal_k29` is the equal neighbourhood.", "",
       "| data | tool | time s | median err ° | p90 err ° | ours/peer | speed-up |",
       "|---|---|---|---|---|---|---|"]
results = {"loads": loads, "rows": [rows[l] for l in order], "goals": {}}
for ds in sorted({r.get("dataset") for r in rows.values() if r.get("group") == "normals"},
                 reverse=True):
    group = [rows[l] for l in order if rows[l].get("group") == "normals" and rows[l]["dataset"] == ds]
    ours = next((r for r in group if tool_of(r["label"]) == "ours"), None)
    for r in group:
        s = r.get("score", {})
        rr = ratio(ours, r) if r is not ours else ("1", "")
        md.append(f"| {ds} ({r['last']['points'] if 'last' in r else '?'} pts) | {tool_of(r['label'])} "
                  f"| {fmt_s(r)} {err_cell(r)} | {s.get('median_deg', float('nan')):.3f} "
                  f"| {s.get('p90_deg', float('nan')):.3f} | {rr[0]} | {rr[1]} |")
    if ours and "median_s" in ours:
        peers = [r for r in group if tool_of(r["label"]) in ("pcl", "open3d") and "median_s" in r]
        if peers:
            fastest = min(peers, key=lambda r: r["median_s"])
            sp = fastest["median_s"] / ours["median_s"]
            acc = ours["score"]["median_deg"] / fastest["score"]["median_deg"]
            results["goals"][f"normals {ds}"] = {
                "vs": tool_of(fastest["label"]), "speedup": sp, "goal": 1.5, "met": sp >= 1.5,
                "median_err_ratio": acc}
md.append("")

# Orientation
md += ["## Orientation (k = 12, same scrambled PCA normals in)", "",
       "`ours mst`: the library's defaults (Hoppe's cost; the viewpoint-conflict term needs "
       "viewpoints, so without them this is Hoppe's cost alone); `ours mst_hoppe`: "
       "cross_edge_weight = conflict_weight = 0 stated explicitly; `ours mst_vp`: with the "
       "viewpoint pseudo-nodes (thesis eq. 2.3); `ours vp`: flip towards the viewpoint (eq. 2.2). "
       "Open3D and CGAL have no per-point viewpoint variant. "
       "`agree`: fraction with n·n_true > 0; `global`: max(agree, 1 − agree); "
       "`per surface`: one free sign per connected true surface (the scene has 6: the room "
       "with what stands on its floor, and 5 floating spheres; the bunny 1) — the consistency "
       "an orientation without viewpoints can reach.", "",
       "| data | tool / mode | time s | agree | global | per surface | ours MST / peer | ours MST+VP / peer |",
       "|---|---|---|---|---|---|---|---|"]
for ds in sorted({r.get("dataset") for r in rows.values() if r.get("group") == "orient"},
                 reverse=True):
    group = [rows[l] for l in order if rows[l].get("group") == "orient" and rows[l]["dataset"] == ds]
    mst = next((r for r in group if r["label"].endswith("ours mst")), None)
    vp = next((r for r in group if r["label"].endswith("ours mst_vp")), None)
    for r in group:
        s = r.get("score", {})
        name = " ".join(r["label"].split()[2:])
        extra = ""
        if "last" in r and "unoriented" in r["last"]:
            extra = f" ({r['last']['unoriented']} left unoriented)"
        is_ours = name.startswith("ours")
        a = ratio(mst, r) if not is_ours else ("", "")
        b = ratio(vp, r) if not is_ours else ("", "")
        md.append(f"| {ds} | {name}{extra} | {fmt_s(r)} {err_cell(r)} | {s.get('agree', float('nan')):.4f} "
                  f"| {s.get('consistent', float('nan')):.4f} | {s.get('consistent_per_surface', float('nan')):.4f} "
                  f"| {a[0]} {('(' + a[1] + ')') if a[1] not in ('', '—') else ''} "
                  f"| {b[0]} {('(' + b[1] + ')') if b[1] not in ('', '—') else ''} |")
    if ds == "scene_200k":
        o3 = next((r for r in group if r["label"].endswith("open3d")), None)
        if o3 and "median_s" in o3:
            hoppe = next((r for r in group if r["label"].endswith("ours mst_hoppe")), None)
            for name, ours in (("mst", mst), ("mst_hoppe", hoppe), ("mst_vp", vp)):
                if ours and "median_s" in ours:
                    sp = o3["median_s"] / ours["median_s"]
                    c_ours = ours["score"]["consistent_per_surface"]
                    c_o3 = o3["score"]["consistent_per_surface"]
                    results["goals"][f"orient_{name}"] = {
                        "vs": "open3d", "speedup": sp, "goal": 3.0,
                        "consistency_ours": c_ours, "consistency_open3d": c_o3,
                        "met": sp >= 3.0 and c_ours >= c_o3}
md.append("")

# Meshing
md += ["## Meshing at equal resolution (same oriented points + true normals in)", "",
       "Our voxel = rho (the library default) or rho/2; PCL's grid spans the bounding box "
       "(+ margin) with cells ≤ our voxel. Scores: compare_surfaces between 300 k samples of "
       "the mesh and the true surface (m).", "",
       "| data | tool | time s | grid / cell | triangles | chamfer | hausdorff | mesh→truth p95 | normal err ° | ours/peer | speed-up |",
       "|---|---|---|---|---|---|---|---|---|---|---|"]
for ds in [d for d in dict.fromkeys(r.get("dataset") for r in rows.values() if r.get("group") == "mesh")]:
    group = [rows[l] for l in order if rows[l].get("group") == "mesh" and rows[l]["dataset"] == ds]
    ours = next((r for r in group if tool_of(r["label"]) == "ours"), None)
    for r in group:
        s = r.get("score", {})
        last = r.get("last", {})
        if "grid" in last:
            grid = f"{'×'.join(map(str, last['grid']))} / {max(last['cell']):.4g}"
        elif "voxel" in last:
            grid = f"sparse, {last.get('field_evaluations', 0)} corners / {last['voxel']:.4g}"
        else:
            grid = ""
        rr = ratio(ours, r) if r is not ours else ("1", "")
        md.append(f"| {ds} | {tool_of(r['label'])} | {fmt_s(r)} {err_cell(r)} | {grid} "
                  f"| {s.get('triangles', '—')} | {s.get('chamfer', float('nan')):.4g} "
                  f"| {s.get('hausdorff', float('nan')):.4g} | {s.get('mesh_to_truth_p95', float('nan')):.4g} "
                  f"| {s.get('normal_err_unsigned_deg', float('nan')):.2f} | {rr[0]} | {rr[1]} |")
        if ds == "scene_200k voxel=rho/1" and r is not ours and "median_s" in r and ours and "median_s" in ours:
            sp = r["median_s"] / ours["median_s"]
            results["goals"][f"mesh ({tool_of(r['label'])})"] = {
                "speedup": sp, "goal": 5.0, "met": sp >= 5.0}
md.append("")

md += ["## Goals of issue 4", "", "| goal | measured | met |", "|---|---|---|"]
for k, g in results["goals"].items():
    extra = ""
    if "median_err_ratio" in g:
        extra = f", median error ours/{g['vs']} = {g['median_err_ratio']:.3f}"
    if "consistency_ours" in g:
        extra = f", per-surface consistency ours {g['consistency_ours']:.4f} vs Open3D {g['consistency_open3d']:.4f}"
    md.append(f"| {k}: ≥ {g['goal']}× faster{(' than ' + g['vs']) if 'vs' in g else ''} "
              f"| {g['speedup']:.2f}×{extra} | {'yes' if g['met'] else '**no**'} |")
md.append("")

open(md_path, "w").write("\n".join(md))
for r in results["rows"]:
    r.pop("last", None)
json.dump(results, open(json_path, "w"), indent=1)
