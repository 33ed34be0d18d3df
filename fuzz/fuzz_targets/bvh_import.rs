//! Fuzzes the BVH importer on arbitrary bytes: it must return an error or a file, never panic,
//! and whatever it accepts must export to text that it accepts again with the same hierarchy and
//! the same global joint positions.
#![no_main]

#[path = "../../crates/inbetween-io/tests/support/round_trip.rs"]
mod round_trip;

libfuzzer_sys::fuzz_target!(|data: &[u8]| round_trip::check_input(data));
