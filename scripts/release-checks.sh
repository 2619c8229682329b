#!/usr/bin/env bash
# The checks run before a release, beyond CI's fast tier: the slow tests (`#[ignore]`: the
# end-to-end `reproduce --quick --retrain`), the API docs of every crate (CI documents the lean
# library crates only), every crate's `cargo package`, and the Python wheel as users install it
# (maturin), with the package's tests against it.
set -euo pipefail
cd "$(dirname "$0")/.."
started=$SECONDS
stage() { echo "== [$((SECONDS - started)) s] $*"; }
stage "slow tests"
cargo test --release --workspace --all-features -- --ignored
stage "API docs of every crate"
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --all-features --no-deps --quiet
stage "cargo package"
# The library crates that carry no unpublished path dependency of their own.
cargo package --no-verify -p swarmcast-core -p swarmcast-lstm --allow-dirty
stage "python wheel"
py="$(mktemp -d)"
trap 'rm -rf "$py"' EXIT
python3 -m venv "$py/venv"
"$py/venv/bin/pip" install --quiet --disable-pip-version-check "maturin>=1.7,<2" numpy pytest matplotlib "distributed>=2024.1"
"$py/venv/bin/maturin" build --release --quiet -m python/Cargo.toml --out "$py/wheels"
"$py/venv/bin/pip" install --quiet --disable-pip-version-check "$py"/wheels/swarmcast-*.whl
cargo build --release --quiet
(cd "$py" && SWARMCAST_BIN="$OLDPWD/target/release/swarmcast" "$py/venv/bin/python" -m pytest -q "$OLDPWD/python/tests")
stage "done"
