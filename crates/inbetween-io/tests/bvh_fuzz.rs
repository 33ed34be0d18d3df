//! A mutation fuzzer that runs in `cargo test`: small BVH texts made here are cut, spliced and
//! garbled, and every result goes through the importer, which must never panic and must
//! round-trip whatever it accepts. `PROPTEST_CASES=100000 cargo test --release --test bvh_fuzz`
//! runs it longer; the cargo-fuzz target in `fuzz/` checks the same property with libFuzzer.

#[path = "support/round_trip.rs"]
mod round_trip;

use proptest::collection::vec;
use proptest::prelude::*;

const CHAIN: &str = "HIERARCHY\nROOT A\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
\tJOINT B\n\t{\n\t\tOFFSET 1 2 3\n\t\tCHANNELS 2 Zrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 0.5 0\n\t\t}\n\t}\n}\n\
MOTION\nFrames: 2\nFrame Time: 0.0333333\n0 1 2 10 20 30 40 50\n0 1 2 -170 89.99 30 40 -50\n";

const PERSON: &str = "HIERARCHY\r\nROOT Hips\r\n{\r\n OFFSET 0 0 0\r\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\r\n\
 JOINT Spine\r\n {\r\n  OFFSET 0 30 0\r\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n\
  JOINT LeftArm\r\n  {\r\n   OFFSET 20 25 0\r\n   CHANNELS 1 Xrotation\r\n  }\r\n\
  JOINT RightArm\r\n  {\r\n   OFFSET -20 25 0\r\n  }\r\n }\r\n\
 JOINT LeftUpLeg\r\n {\r\n  OFFSET 10 -5 0\r\n  CHANNELS 3 Yposition Yrotation Zrotation\r\n }\r\n}\r\n\
MOTION\r\nFrames:  3\r\nFrame Time:\t0.01\r\n\
0 90 0 0 0 0 0 30 0 0 0 0 45 -5 10 20\r\n1 91 2 5 -3 1 2 3 4 5 6 7 8 9 10 11\r\n2 92 4 -45 90 0 1e-3 -2.5e2 .5 0 0 0 0 0 0 0\r\n";

const REST_ONLY: &str = "HIERARCHY\nROOT Root\n{\nOFFSET 0 0 0\nJOINT Hips\n{\nOFFSET 0 95 -400\n\
CHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 80 0\n}\n}\n}\nMOTION\nFrames: 0\nFrame Time: 1\n";

const SEEDS: &[&str] = &[CHAIN, PERSON, REST_ONLY];

/// Pieces of BVH grammar and awkward numbers to splice in.
const TOKENS: &[&str] = &[
    "{",
    "}",
    "\n",
    " ",
    "\t",
    "JOINT X\n{\nOFFSET 1 2 3\n",
    "End Site { OFFSET 0 1 0 }",
    "ROOT R",
    "CHANNELS 3 Xrotation Yrotation Zrotation",
    "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    "CHANNELS 0",
    "CHANNELS 99999999999",
    "Xposition",
    "MOTION\n",
    "Frames: 1\n",
    "Frames: 99999999999999\n",
    "Frame Time: 0\n",
    "nan",
    "inf",
    "-1e39",
    "1e308",
    "1e-320",
    "-0",
    "0x10",
    "é",
    "\u{feff}",
    "\0",
    "HIERARCHY",
];

#[derive(Clone, Debug)]
enum Mutation {
    Delete { at: usize, len: usize },
    Insert { at: usize, token: usize },
    Byte { at: usize, byte: u8 },
    Truncate { at: usize },
    DuplicateLine { at: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1..40_usize).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::Byte { at, byte }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        any::<usize>().prop_map(|at| Mutation::DuplicateLine { at }),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let n = bytes.len().max(1);
    match *m {
        Mutation::Delete { at, len } => {
            let start = at % n;
            let end = (start + len).min(bytes.len());
            bytes.drain(start.min(end)..end);
        }
        Mutation::Insert { at, token } => {
            let at = at % (bytes.len() + 1);
            bytes.splice(at..at, TOKENS[token].bytes());
        }
        Mutation::Byte { at, byte } => {
            if let Some(b) = bytes.get_mut(at % n) {
                *b = byte;
            }
        }
        Mutation::Truncate { at } => bytes.truncate(at % n),
        Mutation::DuplicateLine { at } => {
            let lines: Vec<Vec<u8>> = bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
            let i = at % lines.len();
            let mut out = Vec::with_capacity(bytes.len() * 2);
            for (k, line) in lines.iter().enumerate() {
                out.extend_from_slice(line);
                out.push(b'\n');
                if k == i {
                    out.extend_from_slice(line);
                    out.push(b'\n');
                }
            }
            *bytes = out;
        }
    }
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(300)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_bvh_never_panics_and_round_trips(seed in 0..SEEDS.len(), mutations in vec(mutation(), 0..6)) {
        let mut bytes = SEEDS[seed].as_bytes().to_vec();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        round_trip::check_input(&bytes);
    }
}

#[test]
fn seeds_import() {
    for seed in SEEDS {
        let bvh = inbetween_io::bvh::parse_bvh(seed, "seed.bvh", &Default::default())
            .unwrap_or_else(|e| panic!("{e}"));
        round_trip::assert_reimports(&bvh, &bvh.export_options());
    }
}
