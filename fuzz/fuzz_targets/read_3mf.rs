//! The 3MF reader on any bytes, then `WireMesh::try_new` and placement: nothing may panic.
//! Input that is not a zip is taken as the model XML and packaged (stored, no
//! compression), so the XML parser sees the fuzzer's edits.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if data.starts_with(b"PK") {
        wireplan_fuzz::mesh(data, "fuzz.3mf");
    } else {
        wireplan_fuzz::mesh(&wireplan_fuzz::package_model(data), "fuzz.3mf");
    }
});
