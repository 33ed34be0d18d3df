//! Fuzzes the ASF/AMC importer on arbitrary bytes (the ASF before the first NUL byte, the AMC
//! after it): it must return an error or a file, never panic, and whatever it accepts must export
//! to BVH that imports again with the same joints, frames and global joint positions.
#![no_main]

#[path = "../../crates/inbetween-io/tests/support/asf_check.rs"]
mod asf_check;

libfuzzer_sys::fuzz_target!(|data: &[u8]| asf_check::check_input(data));
