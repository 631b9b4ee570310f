# Sourced by the stacking lever scripts: the demos and dataset of the expert at one commit, made by that
# commit's package (a git worktree under outputs/snapshots/), 150 demos, 128 px cameras, 64 px images.
#   expert_data REV WORK TASK [DEMO OPTION ...]   sets `clsdp` (that package's CLI, an array) and `data`
#   (WORK/TASK.zarr); the options go to `clsdp demos` (e.g. --action-noise 0.01)
# Resumable: finished demos and stores are kept. Run from the repository root.
expert_data() {
  local rev tree demos work=$2 task=$3
  rev=$(git rev-parse --short "$1")
  shift 3
  tree=outputs/snapshots/$rev
  mkdir -p outputs/snapshots "$work"
  [ -d "$tree" ] || git worktree add --detach "$tree" "$rev"
  clsdp=(env PYTHONPATH="$PWD/$tree/src" .venv/bin/python -m clsdp.cli)
  demos=$work/demos
  [ -f "$demos/$task/manifest.json" ] || "${clsdp[@]}" demos --task "$task" --num 150 --workers 2 \
    --camera-height 128 --camera-width 128 --out "$demos" "$@" > "$work/demos.log" 2>&1
  data=$work/$task.zarr
  [ -d "$data" ] || "${clsdp[@]}" data build --demos "$demos/$task" --out "$data" --image-size 64 --val-ratio 0.1
}
