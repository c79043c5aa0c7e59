#!/usr/bin/env bash
# Installs the Debian packages texmap needs, only those missing. Idempotent.
# Runs as root directly, through sudo otherwise.
set -euo pipefail

packages=(
  mesa-vulkan-drivers     # lavapipe, the CPU Vulkan driver
  libvulkan1              # the Vulkan loader, opened at run time
  vulkan-tools            # vulkaninfo, for diagnosing a missing device
  vulkan-validationlayers # the Khronos validation layer, used by the tests
  spirv-tools             # spirv-val / spirv-dis, for inspecting compiled shaders
  xplanet-images          # /usr/share/xplanet/images/earth.jpg, the globe's world map
  python3                 # tools/check_docs.py: the guide quotes --help, every link resolves
  assimp-testmodels       # /usr/share/assimp/models: glTF 2.0 and OBJ test assets (tests/scene.rs)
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

if [ ${#missing[@]} -eq 0 ]; then
  echo "tools/setup.sh: all packages present (${packages[*]})"
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1; then
  sudo=(sudo)
else
  echo "tools/setup.sh: need root or sudo to install: ${missing[*]}" >&2
  exit 1
fi

echo "tools/setup.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "tools/setup.sh: installed ${missing[*]}"
