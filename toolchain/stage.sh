# Sourced by run-main.sh and run-tests.sh: `stage NAME CMD...` runs CMD between two timestamped log lines.
stage() {
  local name="$1"; shift
  local t0=$SECONDS
  echo "==== [$(date +%H:%M:%S)] stage: $name"
  "$@"
  echo "==== [$(date +%H:%M:%S)] stage: $name done in $((SECONDS - t0)) s"
}
