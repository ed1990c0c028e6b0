//! `simulate_text` on any text as G-code against the seed tetrahedron's plan: refused or
//! replayed, never a panic, and a report that adds up.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    wireplan_fuzz::simulate(data);
});
