#!/usr/bin/env bash
# Installs the Debian packages texmap needs, only those missing, and SwiftShader (Google's CPU
# Vulkan driver) as a second device beside lavapipe. Idempotent: what is present is left alone.
# Runs as root directly, through sudo otherwise. Reaches only the Debian archive.
#
#   tools/setup.sh          install what is missing
#   tools/setup.sh --check  install nothing; exit 1 naming what is missing
set -euo pipefail

check_only=0
case "${1:-}" in
  "") ;;
  --check) check_only=1 ;;
  *) echo "tools/setup.sh: unknown argument ${1:?}; usage: tools/setup.sh [--check]" >&2; exit 2 ;;
esac

# SwiftShader comes out of Debian's chromium-common (a 32 MB .deb holding the 5 MB driver,
# which needs only libc, libm and libgcc_s; 156.0.8078.159-1~deb12u1 when this was written), so
# chromium and its ~300 MB of dependencies are never installed: the driver and its manifest are
# extracted here and the manifest registered with the Vulkan loader.
ss_dir=/usr/local/lib/texmap/swiftshader
ss_lib=$ss_dir/libvk_swiftshader.so
ss_manifest=/etc/vulkan/icd.d/texmap_swiftshader_icd.json

packages=(
  mesa-vulkan-drivers     # lavapipe, the CPU Vulkan driver
  libvulkan1              # the Vulkan loader, opened at run time
  vulkan-tools            # vulkaninfo, for diagnosing a missing device
  vulkan-validationlayers # the Khronos validation layer, used by the tests
  spirv-tools             # spirv-val / spirv-dis, for inspecting compiled shaders
  xplanet-images          # /usr/share/xplanet/images/earth.jpg, the globe's world map
  python3                 # tools/check_docs.py: the guide quotes --help, every link resolves
  assimp-testmodels       # /usr/share/assimp/models: glTF 2.0 and OBJ test assets (tests/scene.rs)
  glmark2-data            # /usr/share/glmark2/models/bunny.obj: the demo's noise bunny
)

if ! command -v cargo >/dev/null 2>&1; then
  echo "tools/setup.sh: cargo not found: install Rust 1.85 or later (https://rustup.rs), then rerun" >&2
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# Present: the library, and the registered manifest pointing at it.
swiftshader_present() {
  [ -s "$ss_lib" ] && [ -f "$ss_manifest" ] && grep -qF "\"library_path\": \"$ss_lib\"" "$ss_manifest"
}

if [ ${#missing[@]} -eq 0 ] && swiftshader_present; then
  echo "tools/setup.sh: all packages present (${packages[*]}); SwiftShader registered ($ss_manifest)"
  exit 0
fi

if [ "$check_only" -eq 1 ]; then
  [ ${#missing[@]} -eq 0 ] || echo "tools/setup.sh: missing packages: ${missing[*]}" >&2
  swiftshader_present || echo "tools/setup.sh: SwiftShader is not installed ($ss_lib, $ss_manifest)" >&2
  echo "tools/setup.sh: run tools/setup.sh (as root or with sudo) to install them" >&2
  exit 1
fi

if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1; then
  sudo=(sudo)
else
  echo "tools/setup.sh: need root or sudo to install: ${missing[*]} ${ss_lib}" >&2
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
updated=0
if [ ${#missing[@]} -gt 0 ]; then
  echo "tools/setup.sh: installing ${missing[*]}"
  "${sudo[@]}" apt-get update -qq
  updated=1
  "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "tools/setup.sh: installed ${missing[*]}"
fi

if ! swiftshader_present; then
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
  # apt's download sandbox user (_apt) must be able to write the folder.
  chmod 0777 "$work"
  echo "tools/setup.sh: fetching chromium-common for SwiftShader (32 MB; chromium itself is not installed)"
  # A fresh machine's package lists may be empty or stale: update once, only if the download fails.
  if ! (cd "$work" && apt-get download -qq chromium-common 2>/dev/null); then
    [ "$updated" -eq 1 ] || "${sudo[@]}" apt-get update -qq
    (cd "$work" && apt-get download -qq chromium-common)
  fi
  deb=$(ls "$work"/chromium-common_*.deb)
  dpkg-deb -x "$deb" "$work/root"
  src=$work/root/usr/lib/chromium
  for f in libvk_swiftshader.so vk_swiftshader_icd.json; do
    if [ ! -s "$src/$f" ]; then
      echo "tools/setup.sh: $(basename "$deb") has no usr/lib/chromium/$f; cannot install SwiftShader" >&2
      exit 1
    fi
  done
  # The shipped manifest's library_path is relative to chromium's folder (./libvk_swiftshader.so):
  # point it at the installed library, leaving the rest as shipped.
  sed -E 's#"library_path": *"[^"]*"#"library_path": "'"$ss_lib"'"#' "$src/vk_swiftshader_icd.json" > "$work/manifest.json"
  if ! grep -qF "\"library_path\": \"$ss_lib\"" "$work/manifest.json"; then
    echo "tools/setup.sh: $(basename "$deb")'s vk_swiftshader_icd.json has no library_path to rewrite: $(cat "$src/vk_swiftshader_icd.json")" >&2
    exit 1
  fi
  "${sudo[@]}" install -d -m 0755 "$ss_dir" "$(dirname "$ss_manifest")"
  "${sudo[@]}" install -m 0644 "$src/libvk_swiftshader.so" "$ss_lib"
  echo "tools/setup.sh: installed $ss_lib (from $(basename "$deb"))"
  "${sudo[@]}" install -m 0644 "$work/manifest.json" "$ss_manifest"
  echo "tools/setup.sh: registered SwiftShader with the Vulkan loader ($ss_manifest)"
fi
