#!/usr/bin/env bash
# The installed package as a user consumes it: `cmake --install BUILD --prefix P`, then the
# standalone examples/predict_scenario project configured with find_package(jointpred) against P
# and built, then run on one scenario; its worlds must equal `jointpred predict`'s byte for byte.
# The shared reference checkpoint and scene when present, else a synthetic scene and a tiny model
# trained here for one epoch.
#   install_test.sh BUILD_DIR SOURCE_DIR WORK_DIR
set -euo pipefail
build=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
log=$work/log.txt
fail() { echo "install test: $*" >&2; tail -20 "$log" >&2; exit 1; }
cmake --install "$build" --prefix "$work/prefix" >> "$log" 2>&1 || fail "cmake --install failed"
# The LibTorch the build used (the wheel's is not on the default search path).
# A CUDA LibTorch probes the GPUs at configure time unless TORCH_CUDA_ARCH_LIST is set (its own
# rule, docs/builds.md): pass the build's.
prefix_path=$(sed -n 's/^CMAKE_PREFIX_PATH:[A-Z]*=//p' "$build/CMakeCache.txt")
arch_list=$(sed -n 's/^TORCH_CUDA_ARCH_LIST:[A-Z]*=//p' "$build/CMakeCache.txt")
cmake -S "$src/examples/predict_scenario" -B "$work/example" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      "-DCMAKE_PREFIX_PATH=$work/prefix${prefix_path:+;$prefix_path}" \
      ${arch_list:+"-DTORCH_CUDA_ARCH_LIST=$arch_list"} >> "$log" 2>&1 \
  || fail "configuring the example against the install failed"
cmake --build "$work/example" >> "$log" 2>&1 || fail "building the example failed"
bin=$build/bin/jointpred
shared=${JP_SHARED_DIR:-$src/../shared}
if [[ -f "$shared/golden/simpl_av2_random_seed0.ckpt" ]]; then
  ckpt=$shared/golden/simpl_av2_random_seed0.ckpt
  scene=$(ls -d "$shared"/data/av2/194e339a* | head -1)
else
  "$bin" --log-level warn synth --out "$work/data" --scenarios 8 --seed 3 \
      --splits train=0.5,val=0.5 --quiet >> "$log" 2>&1 || fail "synth failed"
  "$bin" --log-level warn train --config "$src/configs/simpl_small.yaml" --data "$work/data" \
      --out "$work/run" --threads 1 --set run.epochs=1 --set model.d_embed=16 \
      --set model.n_scene_layer=1 --set model.n_scene_head=2 --set run.batch_size=4 \
      >> "$log" 2>&1 || fail "training the tiny model failed"
  ckpt=$work/run/last.ckpt
  scene=$(ls -d "$work"/data/val/*/ | head -1)
fi
"$work/example/predict_scenario" "$ckpt" "$scene" "$work/example.json" | tee -a "$log"
"$bin" --log-level warn predict --checkpoint "$ckpt" --data "$scene" --out "$work/cli.json" \
    >> "$log" 2>&1 || fail "jointpred predict failed"
cmp "$work/example.json" "$work/cli.json" || fail "the example's worlds differ from jointpred predict's"
echo "install test: the installed package's example predicts as jointpred predict does"
