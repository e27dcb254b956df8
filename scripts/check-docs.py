#!/usr/bin/env python3
"""Runs the commands README.md and docs/*.md present as runnable, as written (issue 14).

Every ```sh block in the documents below is a runnable script. The blocks of one document
run in order, as bash with `set -euo pipefail`, in one scratch directory per document, so
later blocks see what earlier ones wrote. In that directory `chronoscan` (and the other
executables) are on PATH from the build, `build/` points at the build directory and `data/`
holds the repository's data/ (links; data/depth/ copied, so blocks never change the tree). Commands ending in `&` are
daemons: they run in the background and are stopped when their block ends.

A document's own example files (the user's scan.ply, exchanges.csv, ...) are stand-ins
created before the first block (see FIXTURES). A comment on the line before a block's
fence classifies it:
  <!-- check: slow -->            minutes of work: run by the release check (--all) only
  <!-- check: manual: REASON -->  not run here (e.g. installs hundreds of packages as root);
                                  the release check lists it with REASON

  python3 scripts/check-docs.py                # the quick blocks (CI)
  python3 scripts/check-docs.py --all          # every block but the manual ones (release check)
  python3 scripts/check-docs.py --list         # the blocks and their class, nothing run
Options: --build DIR (default build), --keep (leave the scratch directories).
"""
import argparse
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

DOCS = ["README.md"] + sorted(glob.glob("docs/*.md")) + ["bench/peers/README.md"]
QUICK_TIMEOUT_S = 300
SLOW_TIMEOUT_S = 3600

# Stand-ins for the user's own files the documents name, made in each scratch directory.
FIXTURES = r"""
# scan.ply: a nodding-laser scan with per-point sensor origins (viewpoints)
chronoscan laser simulate --scene room --seconds 4 --seed 3 --out fixture-cap > /dev/null
chronoscan laser calibrate-timing fixture-cap --json fixture-cal.json > /dev/null
chronoscan laser calibrate-mechanics fixture-cap --calibration fixture-cal.json --json fixture-cal.json > /dev/null
chronoscan laser cloud fixture-cap --calibration fixture-cal.json -o scan.ply > /dev/null
cp data/cache/real/table_scene_mug_stereo_textured.pcd scan.pcd
cp data/cache/real/kitten.xyz kitten.xyz
cp data/cache/real/bunny00.off truth.off
python3 - <<'PY'
import random
random.seed(1)
offset, skew = 0.25, 60e-6          # client minus server, s; client rate error
with open("exchanges.csv", "w") as f, open("scans.csv", "w") as g:
    f.write("client_send,server_recv,server_send,client_recv\n")
    g.write("stamp,value\n")
    for i in range(600):
        s = 100.0 + 0.1 * i                                  # server time, s
        d1, d2 = (0.0005 + random.weibullvariate(3.5e-4, 2.52) for _ in range(2))
        to_client = lambda t: t + offset + skew * (t - 100.0)
        f.write(f"{to_client(s - d1):.9f},{s:.9f},{s + 2e-5:.9f},{to_client(s + 2e-5 + d2):.9f}\n")
        if i % 10 == 5:
            g.write(f"{to_client(s):.9f},{i}\n")
PY
"""

MARK = re.compile(r"<!--\s*check:\s*(slow|manual)\s*(?::\s*(.*?))?\s*-->")


def blocks(path):
    lines = open(path, encoding="utf-8").read().split("\n")
    out, i = [], 0
    while i < len(lines):
        if lines[i].strip() == "```sh":
            mark = MARK.search(lines[i - 1]) if i > 0 else None
            j = i + 1
            while j < len(lines) and lines[j].strip() != "```":
                j += 1
            out.append({"doc": path, "line": i + 1, "body": "\n".join(lines[i + 1:j]),
                        "kind": mark.group(1) if mark else "quick",
                        "reason": (mark.group(2) or "") if mark else ""})
            i = j
        i += 1
    return out


def scratch_for(doc, root, build, base):
    d = os.path.join(base, re.sub(r"[^A-Za-z0-9]+", "_", doc))
    if os.path.isdir(d):
        return d, False
    os.makedirs(d)
    # data/: the repository's, entry by entry, with data/depth copied (a block may write
    # tuned parameters there) so that no block changes the repository.
    os.makedirs(os.path.join(d, "data"))
    for entry in os.listdir(os.path.join(root, "data")):
        src = os.path.join(root, "data", entry)
        if entry == "depth":
            shutil.copytree(src, os.path.join(d, "data", entry))
        else:
            os.symlink(src, os.path.join(d, "data", entry))
    os.symlink(build, os.path.join(d, "build"))
    return d, True


def run_block(b, cwd, env, timeout):
    script = ("set -euo pipefail\n"
              "trap 'jobs -p | xargs -r kill 2>/dev/null; wait 2>/dev/null || true' EXIT\n"
              + b["body"] + "\n")
    t0 = time.monotonic()
    try:
        p = subprocess.run(["bash", "-c", script], cwd=cwd, env=env, timeout=timeout,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        return p.returncode, p.stdout, time.monotonic() - t0
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        return 124, out + f"\n(timed out after {timeout} s)", time.monotonic() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--build", default="build")
    ap.add_argument("--keep", action="store_true")
    args = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    os.chdir(root)
    build = os.path.abspath(args.build)
    all_blocks = [b for doc in DOCS if os.path.exists(doc) for b in blocks(doc)]
    if args.list:
        for b in all_blocks:
            first = b["body"].strip().split("\n")[0][:70]
            print(f"{b['kind']:6s} {b['doc']}:{b['line']}  {first}  {b['reason']}")
        return 0
    if not os.path.exists(os.path.join(build, "bin", "chronoscan")):
        print(f"check-docs: {build}/bin/chronoscan not built", file=sys.stderr)
        return 2
    env = dict(os.environ, PATH=os.path.join(build, "bin") + os.pathsep + os.environ["PATH"])
    base = tempfile.mkdtemp(prefix="chronoscan-docs-")
    failed, ran, skipped = [], 0, []
    for b in all_blocks:
        where = f"{b['doc']}:{b['line']}"
        if b["kind"] == "manual" or (b["kind"] == "slow" and not args.all):
            skipped.append(f"{b['kind']:6s} {where}" + (f"  ({b['reason']})" if b["reason"] else ""))
            continue
        cwd, fresh = scratch_for(b["doc"], root, build, base)
        if fresh:
            rc, out, _ = run_block({"body": FIXTURES}, cwd, env, QUICK_TIMEOUT_S)
            if rc != 0:
                print(out)
                print(f"check-docs: fixtures for {b['doc']} failed", file=sys.stderr)
                return 1
        rc, out, secs = run_block(b, cwd, env, SLOW_TIMEOUT_S if b["kind"] == "slow" else QUICK_TIMEOUT_S)
        ran += 1
        print(f"{'ok  ' if rc == 0 else 'FAIL'} {secs:7.1f} s  {where}", flush=True)
        if rc != 0:
            failed.append(where)
            print("\n".join("    | " + l for l in out.rstrip().split("\n")[-25:]))
    for s in skipped:
        print(f"skip          {s}")
    print(f"check-docs: {ran} blocks run, {len(failed)} failed, {len(skipped)} not run"
          f"{'' if args.all else ' (slow ones: --all)'}; scratch {base}")
    if not args.keep and not failed:
        shutil.rmtree(base, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
