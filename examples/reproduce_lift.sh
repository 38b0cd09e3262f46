#!/usr/bin/env bash
# Lift from scratch on a 2-core CPU, end to end: examples/reproduce.sh for the lift task (see there).
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 OUT_DIR [resnet18|dinov3_vits16]" >&2
  exit 2
fi
exec "$(dirname "$0")/reproduce.sh" lift "$@"
