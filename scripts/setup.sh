#!/usr/bin/env bash
# Installs everything the project needs on a fresh Debian 12 machine (as root) and builds it.
# Idempotent: every step checks whether its result is already there and skips itself if so.
#   scripts/setup.sh           install packages, fetch OpenFOAM headers, build Rust + OpenFOAM side
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cache="$root/.cache"
mkdir -p "$cache"
log() { printf '[setup] %s\n' "$*"; }

# apt-get that waits while another apt (a fresh machine's apt-daily, or a second setup) holds the
# package lock, instead of failing at once; any other error stops the script as before.
# Its standard output is dropped: the steps below only need its errors.
apt_get() {
  local attempt err
  for attempt in $(seq 1 40); do
    if err=$(apt-get -o DPkg::Lock::Timeout=300 "$@" 2>&1 >/dev/null); then
      [ -z "$err" ] || printf '%s\n' "$err" >&2
      return 0
    fi
    if ! grep -q 'Could not get lock' <<<"$err"; then
      printf '%s\n' "$err" >&2
      return 1
    fi
    log "another apt holds the package lock; waiting (try $attempt of 40)"
    sleep 15
  done
  printf '%s\n' "$err" >&2
  return 1
}

# --- 1. Debian packages ------------------------------------------------------------------------
packages=(openfoam libopenfoam liggghts libliggghts-dev python3-numpy python3-matplotlib python3-pytest python3-vtk9)
missing=()
for p in "${packages[@]}" libopenmpi-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  log "installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt_get update -qq
  apt_get install -y -qq "${packages[@]}"
  apt_get install -y -qq --no-install-recommends libopenmpi-dev
else
  log "Debian packages present"
fi

# --- 2. OpenFOAM v1912 headers from Debian's source package (never committed) -----------------
foam_src="$cache/openfoam-src"
if [ ! -f "$foam_src/.lninclude-done" ]; then
  log "fetching OpenFOAM v1912 source headers into $foam_src"
  sources=/etc/apt/sources.list.d/debian.sources
  if [ -f "$sources" ] && ! grep -q '^Types:.*deb-src' "$sources"; then
    sed -i 's/^Types: deb$/Types: deb deb-src/' "$sources"
    apt_get update -qq
  fi
  dl="$cache/openfoam-dl"
  mkdir -p "$dl"
  (cd "$dl" && apt_get source --download-only -qq openfoam)
  tarball=$(ls "$dl"/openfoam_*.orig.tar.* | head -n1)
  rm -rf "$foam_src" && mkdir -p "$foam_src"
  # Only src/ and applications/solvers/incompressible are needed (headers and the turbulence includes).
  top=$(basename "$tarball" | sed -E 's/^openfoam_(.*)\.orig\.tar\..*$/openfoam-OpenFOAM-v\1/')
  tar -xf "$tarball" -C "$foam_src" --strip-components=1 "$top/src" "$top/applications/solvers/incompressible"
  # What wmakeLnInclude does: one folder of symlinks per library.
  find "$foam_src/src" -type d -name Make | while read -r make_dir; do
    lib=$(dirname "$make_dir")
    mkdir -p "$lib/lnInclude"
    find "$lib" -path "$lib/lnInclude" -prune -o -type f \
      \( -name '*.[CHch]' -o -name '*.[ch]xx' -o -name '*.[ch]pp' -o -name '*.cc' -o -name '*.hh' -o -name '*.type' \) \
      -print | while read -r f; do ln -sf "$f" "$lib/lnInclude/$(basename "$f")"; done
  done
  touch "$foam_src/.lninclude-done"
else
  log "OpenFOAM headers present"
fi

# --- 3. Build: Rust library + cxx bridge, then the OpenFOAM side ---------------------------------
. "$root/scripts/rust_flags.sh"
log "building the Rust coupling library (cargo build --release${RUSTFLAGS:+, RUSTFLAGS=$RUSTFLAGS})"
(cd "$root" && cargo build --release -q -p coupling-shim)
log "building the OpenFOAM models and cfdDemPisoFoam"
make -s -C "$root/openfoam-models" -j"$(nproc)" FOAM_SRC="$foam_src/src"
log "done: $root/build/bin/cfdDemPisoFoam"
