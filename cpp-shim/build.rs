// Generates the C++ side of the bridge (header + glue) into target/cxxbridge/, compiled with the
// same language level as the OpenFOAM side so that the one static library links into it.
// include/ holds the plain C++ interfaces the Rust side calls back into (haloExchange.h); the
// OpenFOAM build finds them through ../cpp-shim/include in openfoam-models/Makefile MODEL_DIRS.
fn main() {
    cxx_build::bridges(["src/lib.rs", "src/diagnostics_bridge.rs"])
        .std("c++14")
        .include("include")
        .flag_if_supported("-fPIC")
        .compile("coupling_shim_bridge");
    println!("cargo:rerun-if-changed=src/lib.rs");
    println!("cargo:rerun-if-changed=src/diagnostics_bridge.rs");
    println!("cargo:rerun-if-changed=include/haloExchange.h");
}
