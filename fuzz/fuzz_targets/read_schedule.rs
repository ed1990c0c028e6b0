//! The schedule reader on any bytes; a schedule it accepts goes through `check`, the
//! G-code, SVG, PNG and HTML writers and both 3MF writers, and must survive the JSON and
//! annotated-3MF round trips unchanged.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    wireplan_fuzz::schedule(data);
});
