//! The gltf reader on any bytes, then `WireMesh::try_new` and placement (and, for tiny
//! meshes, the collision graph, the planner and the checker): nothing may panic.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    wireplan_fuzz::mesh(data, "fuzz.gltf");
});
