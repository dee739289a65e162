#!/usr/bin/env bash
# The GPU figures of the performance targets in one run, from prebuilt
# binaries, on a machine that has a GPU but no Rust toolchain or network
# (a cluster node, a rented GPU box). `make gpu-kit` prepares, on a machine
# with the toolchain:
#   .devbin/  kennel, sensor_bench and texture_bench, release, stripped
#   .gl/      Debian's Vulkan loader packages (libvulkan1 and friends), for
#             hosts whose image has a GPU driver but no loader
# Copy the repository with both to the GPU machine and run this from its
# root: `bash scripts/gpu_bench.sh`. It writes the JSON of each
# `kennel bench` and a log under $OUT (default ./gpu-bench-out); it takes a
# few minutes on a 16-core machine, longer on a small CPU (set FRAMES lower).
# It refuses to report a CPU adapter (lavapipe, llvmpipe) as the GPU's
# figures unless ALLOW_CPU=1, and exits non-zero when a step fails.
set -u -o pipefail
status=0
cd "$(dirname "$0")/.."
OUT=${OUT:-gpu-bench-out}
FRAMES=${FRAMES:-32}
BIN=.devbin
mkdir -p "$OUT"
exec > >(tee "$OUT/gpu_bench.log") 2>&1

# the Vulkan loader, where the image lacks one
if ! ldconfig -p | grep -q libvulkan.so.1 && ls .gl/*.deb >/dev/null 2>&1; then
    for f in .gl/*.deb; do dpkg -x "$f" /; done
    ldconfig
fi
# NVIDIA's ICD: where the container keeps it outside the standard paths, or
# in them (VK_DRIVER_FILES for loaders from 1.3.207, VK_ICD_FILENAMES before)
for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json \
    /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json; do
    if [ -f "$icd" ]; then
        export VK_DRIVER_FILES=$icd VK_ICD_FILENAMES=$icd
        egl=$(dirname "$(dirname "$(dirname "$icd")")")/glvnd/egl_vendor.d/10_nvidia.json
        [ -f "$egl" ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$egl
        break
    fi
done
echo "== Vulkan ICDs: ${VK_DRIVER_FILES:-none set}"
ls /usr/local/nvidia/share/vulkan/icd.d /usr/share/vulkan/icd.d /etc/vulkan/icd.d 2>/dev/null
export MIMALLOC_PURGE_DELAY=-1
# the Vulkan loader complains without it, harmlessly
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}

echo "== machine: $(nproc) cores"
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
for b in kennel sensor_bench texture_bench; do
    [ -x $BIN/$b ] || { echo "missing $BIN/$b: run 'make gpu-kit' where cargo is"; exit 1; }
done

# the adapter wgpu takes: a GPU, or refuse (a container without the GPU's
# Vulkan driver gets lavapipe, whose figures are the CPU's)
# (the whole output first: grep -m1 on a pipe would stop reading early, and
# under pipefail the writer's SIGPIPE fails the probe)
probe_out=$($BIN/sensor_bench 8 urban-street wgpu day 2>&1) || true
probe=$(grep -m1 '^adapter:' <<< "$probe_out") || {
    echo "no wgpu adapter: see the ICD list above"; echo "$probe_out" | tail -5; exit 1; }
echo "== $probe"
case "$probe" in
    *DiscreteGpu*|*IntegratedGpu*|*VirtualGpu*) ;;
    *) [ "${ALLOW_CPU:-0}" = 1 ] || { echo "the adapter is not a GPU; ALLOW_CPU=1 measures it anyway"; exit 1; } ;;
esac

# the default config with the wgpu renderer (the raster's views on the GPU)
$BIN/kennel config default | sed 's/^renderer = "raster"/renderer = "wgpu"/' > "$OUT/wgpu.toml"
grep -q '^renderer = "wgpu"' "$OUT/wgpu.toml" || { echo "no renderer key in the default config"; exit 1; }

echo "== one frame's four sensors, urban street (medians of 5 frames)"
for lighting in day night; do
    for r in wgpu raster; do
        echo "-- $r, $lighting, all cores"
        $BIN/sensor_bench 1 urban-street $r $lighting | grep -E "adapter|ms|supersampled" || status=1
    done
done
echo "-- raster, day, 2 threads (the 2-core target's work on this CPU)"
RAYON_NUM_THREADS=2 $BIN/sensor_bench 1 urban-street raster day | grep -E "all sensors" || status=1

echo "== the surface texture: CPU against the compute shader"
$BIN/texture_bench || status=1

echo "== kennel bench, $FRAMES frames (frames_per_s, stages_ms per frame)"
run_bench() {
    local name=$1
    shift
    $BIN/kennel bench --frames "$FRAMES" "$@" > "$OUT/bench_$name.json" || { echo "bench $name failed"; status=1; return; }
    echo "-- $name"
    grep -E '"(renderer|name|device_type|threads|frames_per_s|frames_per_s_sustained|frames_per_s_with_setup|setup_ms|pal|polar|thermal|lidar|encode_write)"' "$OUT/bench_$name.json"
}
run_bench wgpu --config "$OUT/wgpu.toml"
run_bench raster
run_bench raster_2threads --threads 2
echo "== done"
exit $status
