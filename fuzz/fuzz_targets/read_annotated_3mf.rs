//! The annotated-3MF schedule reader. A zip is read as it is; other input is split at its
//! first NUL byte into the model XML and the embedded schedule JSON, which are packaged
//! as wireplan writes them (stored), so the parsers see the fuzzer's edits. A schedule it
//! accepts goes through everything `read_schedule` does.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if data.starts_with(b"PK") {
        wireplan_fuzz::schedule(data);
    } else {
        let (model, json) = match data.iter().position(|&b| b == 0) {
            Some(k) => (&data[..k], &data[k + 1..]),
            None => (data, &b""[..]),
        };
        wireplan_fuzz::schedule(&wireplan_fuzz::package_annotated(model, json));
    }
});
