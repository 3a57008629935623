// Generates the C++ side of the bridge (header + glue) into target/cxxbridge/, compiled with the
// same language level as the OpenFOAM side so that the one static library links into it.
fn main() {
    cxx_build::bridge("src/lib.rs").std("c++14").flag_if_supported("-fPIC").compile("coupling_shim_bridge");
    println!("cargo:rerun-if-changed=src/lib.rs");
}
