#!/usr/bin/env bash
# Refreshes the pinned copy of three.js that the app's page loads (src/lilac/app/static/vendor/three/).
# The copy is committed, so neither `make setup` nor the page needs the network or npm: run this
# only to change the version. npm fetches the tarball (and checks the registry's integrity hash);
# we keep the two build files, the orbit controls and the license, and point the controls' bare
# `from 'three'` at the local build (the page's CSP forbids the inline import map it would need).
set -euo pipefail
VERSION="${1:-0.187.0}"
DEST="$(cd "$(dirname "$0")/.." && pwd)/src/lilac/app/static/vendor/three"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
(cd "$WORK" && npm pack --silent "three@$VERSION" >/dev/null && tar xzf "three-$VERSION.tgz")
rm -rf "$DEST" && mkdir -p "$DEST"
cp "$WORK/package/LICENSE" "$WORK/package/build/three.module.js" "$WORK/package/build/three.core.js" "$DEST/"
sed "s#from 'three';#from './three.module.js';#" "$WORK/package/examples/jsm/controls/OrbitControls.js" >"$DEST/OrbitControls.js"
cat >"$DEST/VERSION" <<TEXT
three $VERSION from the npm registry (integrity $(npm view "three@$VERSION" dist.integrity)), MIT (LICENSE).
Files: build/three.module.js, build/three.core.js, and examples/jsm/controls/OrbitControls.js with
its import of 'three' rewritten to ./three.module.js. Refresh with scripts/vendor-three.sh VERSION.
TEXT
echo "three $VERSION -> $DEST"
