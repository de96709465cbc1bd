#!/usr/bin/env bash
# The test command (README.md): the Rust tests, then the Python bindings'.
#
#   scripts/test.sh                        all of it (Ray tests included)
#   GRASPSYNTH_SKIP_RAY=1 scripts/test.sh  without Ray (not installed; the
#                                          tests marked `ray` deselected)
#
# 1. cargo test --workspace --release (CARGO_LOCKED=1 adds --locked, as CI).
# 2. A virtual environment, target/venv (GRASPSYNTH_VENV to move it), from
#    python3 (PYTHON to choose another), with maturin, numpy, pytest and ray
#    from PyPI (pip does nothing when they are there).
# 3. The wheel, built by maturin in the release profile into the workspace's
#    target directory (CARGO_TARGET_DIR honoured): it reuses every
#    dependency step 1 compiled; installed into the environment.
# 4. pytest python/tests, against the CLI binary of step 1.
set -euo pipefail
cd "$(dirname "$0")/.."
LOCKED=()
[[ "${CARGO_LOCKED:-0}" == 1 ]] && LOCKED=(--locked)
RAY=1
[[ "${GRASPSYNTH_SKIP_RAY:-0}" == 1 ]] && RAY=0
TARGET=${CARGO_TARGET_DIR:-target}

echo "== cargo test --workspace --release"
cargo test --workspace --release "${LOCKED[@]}"
# The CLI the Python tests compare with (built by step 1 already; cheap).
cargo build --release -p graspsynth "${LOCKED[@]}"

echo "== Python environment"
VENV=${GRASPSYNTH_VENV:-target/venv}
if [[ ! -x $VENV/bin/python ]]; then
  "${PYTHON:-python3}" -m venv "$VENV"
fi
PKGS=("maturin>=1.5,<2" "numpy>=1.22" "pytest>=7")
[[ $RAY == 1 ]] && PKGS+=("ray>=2.9")
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "${PKGS[@]}"

echo "== wheel (maturin, release profile, $TARGET)"
WHEELS=$TARGET/wheels
rm -rf "$WHEELS"
start=$(date +%s)
(cd python && "../$VENV/bin/maturin" build --release "${LOCKED[@]}" --out "$(cd .. && realpath -m "$WHEELS")")
echo "wheel built in $(($(date +%s) - start)) s: $(ls "$WHEELS"/graspsynth-*.whl) ($(du -k "$WHEELS"/graspsynth-*.whl | cut -f1) KiB)"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$WHEELS"/graspsynth-*.whl

echo "== pytest"
export GRASPSYNTH_CLI=${GRASPSYNTH_CLI:-$(realpath "$TARGET/release/graspsynth")}
if [[ $RAY == 1 ]]; then
  GRASPSYNTH_REQUIRE_RAY=1 "$VENV/bin/python" -m pytest -q python/tests
else
  "$VENV/bin/python" -m pytest -q -m "not ray" python/tests
fi
