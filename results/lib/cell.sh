# shellcheck shell=bash
# The commands of one evidence cell's sweep (results/<cell>/sweep.sh sets the variables below, then sources this).
#
#   sweep.sh start    # make the worktree if missing, put the committed logs back, run (background)
#   sweep.sh sync     # copy the runs' logs (no checkpoints) into results/<cell>/runs,
#                     # and the pretrained encoders (2.5 MB each) into results/<cell>/pretraining_cache
#   sweep.sh status   # the sweep's progress view
#   sweep.sh pack     # each run's current checkpoint (one step folder, its link, the logs) as
#                     # results/<cell>/carry/<algo>/<task>/<variant>/seed<k>.tar.zst, never committed;
#                     # 'start' unpacks them into a new machine's worktree before the sweep resumes
#   sweep.sh report   # prodvi report of the committed logs into results/<cell>/report (REPORT_ARGS, then any
#                     # further flags, e.g. --no-plots); while the cell runs it covers the runs so far
#
# start refuses to run when the packages that decide the numbers (versions.json: those every run recorded in its
# run.json) differ from the installed ones, and prints the pip command that installs the cell's; a new machine's
# 'pip install -e .[all]' may resolve newer ones (2026-12-23: mujoco 4.2.0 and dm-control 1.0.54 for 4.1.0 and 1.0.53).
#
# Set by the cell: REV (the revision every run runs under), CELL (the folder name under results/), TASK, SWEEP_ARGS
# (the protocol's flags), DEFAULT_STEPS, DEFAULT_VARIANTS, DEFAULT_SEEDS; optionally WT_NAME (the worktree folder) and
# REPORT_ARGS (the report's flags).
# From the caller's environment: STEPS, VARIANTS, SEEDS (a subset first: a run whose distillation it waits for joins the
# back of Ray's queue), CPUS_PER_TRIAL (2: one run at a time on two torch threads), PYTHON, PRODVI_WORKTREE.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[1]}")" && pwd)"
REPO="$(git -C "$HERE" rev-parse --show-toplevel)"
WT="${PRODVI_WORKTREE:-$(dirname "$REPO")/${WT_NAME:-${CELL}_wt}}"
SWEEP="$WT/sweeps/$CELL"
PY="${PYTHON:-python}"
run() {
  cd "$WT"
  # RAY_memory_monitor_refresh_ms=0: Ray's memory monitor kills its own workers when the machine is short of
  # memory, whoever uses it (here: other work beside the sweep, 11 kills in one session); the kernel picks instead
  RAY_memory_monitor_refresh_ms=0 PYTHONPATH="$WT" PRODVI_CACHE="$WT/.cache" MUJOCO_GL=disable OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
    nice -n 10 "$PY" -m sb3_prodvi.cli sweep --out "$SWEEP" "$@"
}
copy_logs() {  # FROM TO keep|overwrite: sweep.json and the runs' logs, never checkpoints
  "$PY" - "$@" <<'PY'
import shutil, sys
from pathlib import Path
src, dst, mode = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
logs = {"config.json", "evaluations.jsonl", "result.json", "run.json"}
for f in [src / "sweep.json", *sorted((src / "runs").rglob("*"))]:
    rel = f.relative_to(src)
    if not f.is_file() or "checkpoints" in rel.parts or not (
            f.name in logs | {"sweep.json"} or f.name.endswith((".monitor.csv", ".log")) and not f.is_symlink()):
        continue
    if mode == "keep" and (dst / rel).exists():
        continue
    (dst / rel).parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(f, dst / rel)
if mode == "overwrite":  # a finished run being extended has lost its result.json: so does its copy
    for f in sorted((dst / "runs").rglob("result.json")):
        if (src / f.relative_to(dst)).parent.is_dir() and not (src / f.relative_to(dst)).exists():
            f.unlink()
PY
}
check_versions() {  # the packages that decide the numbers must be those the sweep's runs recorded
  "$PY" - "$HERE/versions.json" <<'PY'
import json, sys
from importlib.metadata import PackageNotFoundError, version
want = json.load(open(sys.argv[1]))
def have(name):
    try:
        return version(name)
    except PackageNotFoundError:
        return "missing"
wrong = {name: (v, have(name)) for name, v in want.items() if have(name) != v}
if wrong:
    sys.exit(f"the installed packages differ from the sweep's ({sys.argv[1]}): "
             + ", ".join(f"{n} {h} (sweep: {v})" for n, (v, h) in wrong.items())
             + "\n  fix: pip install " + " ".join(f"{n}=={v}" for n, (v, _) in wrong.items()))
PY
}
cell_main() {
  case "${1:-status}" in
    start)
      check_versions
      [ -d "$WT" ] || git -C "$REPO" worktree add --detach "$WT" "$REV"
      [ "$(git -C "$WT" rev-parse HEAD)" = "$REV" ] || { echo "$WT is not at $REV" >&2; exit 2; }
      mkdir -p "$SWEEP"
      # logs of runs this machine does not have yet (a new machine: finished runs count as done, partial ones restart)
      [ -d "$HERE/runs" ] && copy_logs "$HERE" "$SWEEP" keep
      # distillations already done (a 7M x 5 pretraining is 25 min idle, hours under load): keyed by what ran
      mkdir -p "$WT/.cache"
      [ -d "$HERE/pretraining_cache" ] && cp -n "$HERE/pretraining_cache/"*.pt "$WT/.cache/" 2>/dev/null || true
      # checkpoints carried from an earlier machine (sweep.sh pack): only into a run that has none here
      if [ -d "$HERE/carry" ]; then
        (cd "$HERE/carry" && find . -name 'seed*.tar.zst' | sort) | while read -r t; do
          rel="${t#./}"; rel="${rel%.tar.zst}"
          if [ ! -L "$SWEEP/runs/$rel/checkpoint" ]; then
            mkdir -p "$SWEEP/runs/$(dirname "$rel")"
            rm -rf "$SWEEP/runs/$rel"
            zstd -dc "$HERE/carry/$t" | tar -x -C "$SWEEP/runs/$(dirname "$rel")"
            echo "unpacked the carried checkpoint of $rel: $(readlink "$SWEEP/runs/$rel/checkpoint")"
          fi
        done
      fi
      # shellcheck disable=SC2086
      run --tasks "$TASK" --variants "${VARIANTS:-$DEFAULT_VARIANTS}" --seeds "${SEEDS:-$DEFAULT_SEEDS}" \
        --steps "${STEPS:-$DEFAULT_STEPS}" $SWEEP_ARGS --cpus-per-trial "${CPUS_PER_TRIAL:-1}" \
        >> "$WT/sweep_driver.log" 2>&1 &
      echo "sweep started in the background: $WT/sweep_driver.log" ;;
    sync)
      copy_logs "$SWEEP" "$HERE" overwrite
      mkdir -p "$HERE/pretraining_cache"
      for f in "$WT/.cache/"*.pt; do [ -e "$f" ] && cp -n "$f" "$HERE/pretraining_cache/"; done; true ;;
    status) run --status ;;
    report)  # from the logs in the repository: the runs so far (an interim report while the cell runs)
      shift
      # shellcheck disable=SC2086
      nice -n 10 "$PY" -m sb3_prodvi.cli report "$HERE" ${REPORT_ARGS:-} "$@" ;;
    pack)
      (cd "$SWEEP/runs" && find . -name checkpoint -type l | sort) | while read -r link; do
        run_dir="$(dirname "${link#./}")"; parent="$(dirname "$run_dir")"; name="$(basename "$run_dir")"
        step="$(readlink "$SWEEP/runs/$run_dir/checkpoint")"
        out="$HERE/carry/$run_dir.tar.zst"; mkdir -p "$(dirname "$out")"
        # the current step folder and the links to it, and the logs (with the run's .log beside its folder, which a new
        # machine's start would otherwise take from the last commit); not older folders, best_model.zip or heartbeats
        (cd "$SWEEP/runs/$parent" && { find "$name" -path "$name/checkpoints/*" -prune -o -path "$name/.eval_tmp" -prune \
           -o ! -name '*.running' ! -name best_model.zip -print; find "$name/$step"; [ ! -f "$name.log" ] || echo "$name.log"; } \
           | tar -c --no-recursion -T - | nice zstd -q -3 -f -o "$out.tmp") && mv "$out.tmp" "$out"
        echo "$out: $(du -h "$out" | cut -f1) ($step)"
      done ;;
    *) echo "usage: $0 start|sync|status|pack|report" >&2; exit 2 ;;
  esac
}
