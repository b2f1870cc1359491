#!/usr/bin/env bash
# The report's 3D view: three.js with its GLTFLoader and OrbitControls from the npm registry
# (versions and hashes pinned in js/viewer/package-lock.json), bundled by esbuild into one script
# inside the Python package, with three.js's licence beside it. Run before building the wheel;
# scripts/setup.sh runs it. Without it the report states that its 3D view is not available.
set -euo pipefail
cd "$(dirname "$0")/.."
src=js/viewer
out=python/tsunamisph/report/vendor
bundle=$out/three-viewer.js
if [ -f "$bundle" ] && [ -z "$(find "$src/package-lock.json" "$src/entry.js" -newer "$bundle" 2>/dev/null)" ]; then
  exit 0
fi
command -v npm >/dev/null || { echo "vendor-js: npm not found: install Node.js and npm (apt-get install nodejs npm)" >&2; exit 1; }
echo "vendor-js: bundling three.js for the report -> $bundle"
(cd "$src" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
mkdir -p "$out"
"$src/node_modules/.bin/esbuild" "$src/entry.js" --bundle --minify --format=iife \
  --legal-comments=eof --log-level=warning --outfile="$bundle.tmp"
cp "$src/node_modules/three/LICENSE" "$out/LICENSE-three.txt"
version=$(node -p "require('./$src/node_modules/three/package.json').version")
printf '{"three": "%s"}\n' "$version" > "$out/versions.json"
mv "$bundle.tmp" "$bundle"
