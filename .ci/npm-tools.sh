#!/usr/bin/env bash
# Node tools the tests use, installed from the npm registry into target/npm-tools (not committed):
# the Khronos glTF validator, run on exported .gltf/.glb files by tests/export_cli.rs.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v npm >/dev/null 2>&1; then
  echo "warning: npm not found; the glTF validator test will fail in CI"
  exit 0
fi
dir=target/npm-tools
if [ ! -d "$dir/node_modules/gltf-validator" ]; then
  mkdir -p "$dir"
  npm install --silent --no-audit --no-fund --prefix "$dir" gltf-validator@2.0.0-dev.3.10 >/dev/null \
    || echo "warning: could not install gltf-validator"
fi
