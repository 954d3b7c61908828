#!/usr/bin/env bash
# The GPU path on a machine with a GPU: builds the wgpu binaries, runs the wgpu tests against
# flex, then times inference and training on wgpu, and writes the JSON reports and the build,
# test and adapter logs into the folder it is given (default: $OUT).
#
#   tests/gpu-bench.sh [OUT_DIR]
#
# Environment:
#   PAM_WGPU     the wgpu device (default wgpu: a high-power GPU first; wgpu:0 the first
#                discrete GPU; wgpu:cpu Mesa's lavapipe, for a dry run without a GPU)
#   PAM_BIN_DIR  a folder with pam-infer, pam-train and the wgpu test binaries built
#                elsewhere (`infer-*`, `pam_train-*` from `cargo test --no-run`): no build
#   PAM_QUICK=1  one network size and one repetition per figure (a dry run)
#
# Offline: the build needs the crates in cargo's cache or vendored (`cargo fetch` beforehand).
# The DenseFusion fixture tests read ../shared beside the checkout, or $PAM_SHARED; without
# it they say they skip (and fail under CI=true).
set -euo pipefail
cd "$(dirname "$0")/.."

out=${1:-${OUT:-}}
if [ -z "$out" ]; then
    echo "usage: tests/gpu-bench.sh OUT_DIR (or set OUT)" >&2
    exit 2
fi
mkdir -p "$out"
backend=${PAM_WGPU:-wgpu}
start=$(date +%s)
step() { echo "== $1 ($(($(date +%s) - start)) s)"; }
# wgpu's Vulkan loader warns without it; a private one keeps logs clean.
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}

step "build"
if [ -n "${PAM_BIN_DIR:-}" ]; then
    bin=$PAM_BIN_DIR
    echo "binaries from $bin" | tee "$out/build.log"
else
    bin=target/release
    {
        cargo build --release --offline --locked -p pam-infer -p pam-train --features wgpu
        cargo test --release --offline --locked -p pam-infer -p pam-train --features wgpu \
            --no-run --message-format short
    } >"$out/build.log" 2>&1 || {
        tail -20 "$out/build.log"
        echo "the wgpu build failed: see build.log" >&2
        exit 1
    }
    # The test executables, from cargo's "Executable" lines.
    mkdir -p target/gpu-tests
    grep -o 'target/release/deps/[a-z_]*-[0-9a-f]*' "$out/build.log" | sort -u |
        while read -r f; do cp "$f" target/gpu-tests/; done
fi

step "adapter"
if ! "$bin/pam-infer" devices --backend "$backend" | tee "$out/adapter.log"; then
    echo "no wgpu adapter for $backend: see adapter.log" >&2
    exit 1
fi
(vulkaninfo --summary 2>&1 || echo "vulkaninfo is not installed") >>"$out/adapter.log"

step "wgpu tests against flex"
tests_dir=${PAM_BIN_DIR:-target/gpu-tests}
status=0
for t in "$tests_dir"/infer-* "$tests_dir"/pam_train-*; do
    [ -x "$t" ] || continue
    PAM_TEST_BACKEND=$backend "$t" wgpu densefusion_fixture 2>&1 | tee -a "$out/tests.log" ||
        status=1
done
if [ $status -ne 0 ]; then
    echo "wgpu tests failed: see tests.log" >&2
fi

if [ "${PAM_QUICK:-0}" = 1 ]; then
    sizes=cpu repeats=1 points=500
else
    sizes=full,cpu repeats=10 points=500,1000
fi
step "pam-infer bench on $backend"
"$bin/pam-infer" bench --backend "$backend" --config "$sizes" --points "$points" \
    --repeats "$repeats" --json >"$out/infer-bench.json" 2>"$out/infer-bench.log"
step "pam-train bench on $backend"
"$bin/pam-train" bench --device "$backend" --config "$sizes" --pam base,pam --points "$points" \
    --repeats "$repeats" --json >"$out/train-bench.json" 2>"$out/train-bench.log"
step "done"
exit $status
