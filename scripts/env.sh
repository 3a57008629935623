# Source this to use the project's solver and OpenFOAM's tools from a shell:
#   . scripts/env.sh
_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export WM_PROJECT_DIR=${WM_PROJECT_DIR:-/usr/share/openfoam}
export PATH="$_root/build/bin:$PATH"
# mpirun refuses to run as root without these (CI and these machines run as root).
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# The CPU level setup.sh builds the Rust crates for, so that cargo commands here match it.
. "$_root/scripts/rust_flags.sh"
unset _root
