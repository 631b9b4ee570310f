# Sourced by the stacking lever scripts: the demos and dataset of the expert at one commit, made by that
# commit's package (a git worktree under outputs/snapshots/), 150 demos, 128 px cameras, 64 px images.
#   expert_data REV WORK TASK    sets `clsdp` (that package's CLI, an array) and `data` (WORK/TASK.zarr)
# Resumable: finished demos and stores are kept. Run from the repository root.
expert_data() {
  local rev tree demos
  rev=$(git rev-parse --short "$1")
  tree=outputs/snapshots/$rev
  mkdir -p outputs/snapshots "$2"
  [ -d "$tree" ] || git worktree add --detach "$tree" "$rev"
  clsdp=(env PYTHONPATH="$PWD/$tree/src" .venv/bin/python -m clsdp.cli)
  demos=$2/demos
  [ -f "$demos/$3/manifest.json" ] || "${clsdp[@]}" demos --task "$3" --num 150 --workers 2 \
    --camera-height 128 --camera-width 128 --out "$demos" > "$2/demos.log" 2>&1
  data=$2/$3.zarr
  [ -d "$data" ] || "${clsdp[@]}" data build --demos "$demos/$3" --out "$data" --image-size 64 --val-ratio 0.1
}
