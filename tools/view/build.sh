#!/usr/bin/env bash
# Rebuild the browser side of `graspsynth view`: bundle src/viewer.js with
# the pinned three.js (package-lock.json) into one minified classic script,
# crates/graspsynth/vendor/view.min.js, which the binary embeds and writes
# next to each page (a classic script, not an ES module: browsers refuse
# module scripts from file:// pages). Also copies three.js's licence.
# Run after changing src/viewer.js or the pinned versions, and commit both
# outputs; tests/view_html.rs checks the committed bundle is this build
# (it runs this script with OUT=<temporary directory>).
set -euo pipefail
cd "$(dirname "$0")"
[ -x node_modules/.bin/esbuild ] && [ -d node_modules/three ] || npm ci --no-audit --no-fund
out=${OUT:-../../crates/graspsynth/vendor}   # OUT=DIR: build elsewhere (the test)
mkdir -p "$out"
three=$(node -p 'JSON.parse(require("fs").readFileSync("node_modules/three/package.json")).version')
esb=$(node_modules/.bin/esbuild --version)
node_modules/.bin/esbuild src/viewer.js --bundle --minify --format=iife \
  --target=es2020 --legal-comments=inline --log-level=warning \
  "--banner:js=/* graspsynth view (tools/view/src/viewer.js) with three.js $three (MIT licence: view-three-LICENSE.txt), bundled by esbuild $esb. Rebuild: tools/view/build.sh */" \
  --outfile="$out/view.min.js"
cp node_modules/three/LICENSE "$out/view-three-LICENSE.txt"
