# Sourced by setup.sh, test.sh and env.sh: the CPU level the Rust kernels are compiled for.
#
# On an x86-64 CPU with the x86-64-v3 instructions (AVX2, FMA, BMI2, ...: Intel since Haswell,
# 2013, AMD since Zen, 2017) the Rust crates are built for that level, which makes the coupling
# kernels 1.4-1.6x faster (the diffusion sub-steps and the PCM pass, docs/performance.md) with
# the same results to the bit: Rust never fuses a multiply and an add unless asked, so the
# wider instructions do the same IEEE operations. Binaries built so do not run on an older
# CPU; for a build that must (a cluster whose nodes are older than the machine that builds),
# set RUSTFLAGS yourself before building, e.g. RUSTFLAGS="-C target-cpu=x86-64", which is then
# left as it is.
if [ -z "${RUSTFLAGS+set}" ] && [ "$(uname -m)" = x86_64 ] && [ -r /proc/cpuinfo ]; then
  _flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
  _v3=yes
  for _f in avx avx2 bmi1 bmi2 f16c fma abm movbe xsave; do
    case " ${_flags#*:} " in *" $_f "*) ;; *) _v3=no ;; esac
  done
  if [ "$_v3" = yes ]; then export RUSTFLAGS="-C target-cpu=x86-64-v3"; fi
  unset _flags _v3 _f
fi
