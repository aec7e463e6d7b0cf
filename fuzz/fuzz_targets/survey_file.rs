#![no_main]

use libfuzzer_sys::fuzz_target;
use lumisurvey_fuzz::targets;

fuzz_target!(|data: &[u8]| targets::survey_file(data));
