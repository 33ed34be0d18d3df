//! A mutation fuzzer that runs in `cargo test`: small ASF and AMC texts made here are cut,
//! spliced and garbled, and every pair goes through the importer, which must never panic and
//! must round-trip (through BVH) whatever it accepts.
//! `PROPTEST_CASES=100000 cargo test -p inbetween-io --test asf_fuzz` runs it longer; the
//! cargo-fuzz target `asf_import` in `fuzz/` checks the same property with libFuzzer.

#[path = "support/asf_check.rs"]
mod asf_check;

use proptest::collection::vec;
use proptest::prelude::*;

/// A small person: a root, two legs (one bone without dofs), a spine with a branch, and arms
/// with turned `axis` frames, dofs in CMU's order and in others.
const PERSON_ASF: &str = "# hand-written for the fuzzer\n:version 1.10\n:name VICON\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n\
:documentation\n   made in a test\n:root\n   order TX TY TZ RX RY RZ\n   axis XYZ\n   position 0 0 0\n   orientation 0 0 0\n\
:bonedata\n  begin\n     id 1\n     name lhipjoint\n     direction 0.6 -0.7 0.2\n     length 2.5\n     axis 0 0 0  XYZ\n  end\n\
  begin\n     id 2\n     name lfemur\n     direction 0.34202 -0.939693 0\n     length 7.5\n     axis 0 0 20  XYZ\n    dof rx ry rz\n\
    limits (-160.0 20.0)\n           (-70.0 70.0)\n           (-60.0 70.0)\n  end\n\
  begin\n     id 3\n     name rfemur\n     direction -0.34202 -0.939693 0\n     length 7.5\n     axis 0 0 -20  XYZ\n    dof rz rx\n\
    limits (-inf inf) (-10 10)\n  end\n\
  begin\n     id 4\n     name lowerback\n     direction 0 1 0\n     length 2\n     axis 0 0 0  XYZ\n    dof rx ry rz\n  end\n\
  begin\n     id 5\n     name thorax\n     direction 0 1 0.1\n     length 2\n     axis 10 0 0  ZYX\n    dof ry\n  end\n\
  begin\n     id 6\n     name lhumerus\n     direction 1 0 0\n     length 4.8\n     axis 180 -30 -90  XYZ\n    dof rx ry rz\n  end\n\
  begin\n     id 7\n     name rhumerus\n     direction -1 0 0\n     length 4.8\n     axis 180 30 90  XYZ\n    dof rz ry rx\n  end\n\
:hierarchy\n  begin\n    root lhipjoint rfemur lowerback\n    lhipjoint lfemur\n    lowerback thorax\n    thorax lhumerus rhumerus\n  end\n";

const PERSON_AMC: &str = "#!OML:ASF person.asf\n:FULLY-SPECIFIED\n:DEGREES\n\
1\nroot 10.4 16.7 -30.1 -2.4 -9.8 -3.0\nlfemur -28 -1 -20\nrfemur 16 1.9\nlowerback 7.8 1.5 6.3\nthorax 1.3\nlhumerus -51 32 64\nrhumerus -9 14 -82\n\
2\nroot 10.5 16.6 -29.9 -2.6 -10 -2.8\nrfemur 17 2\nlfemur -27 -1.1 -19\nlowerback 7.4 1.6 6.0\nthorax 1.35\nlhumerus -50 31 65\nrhumerus -9.5 15 -81\n";

/// The same skeleton in radians, with a root preset and a permuted order.
const RADIAN_ASF: &str = ":units\n length 1\n angle rad\n:root\n order RZ TX TY RX TZ RY\n axis ZYX\n position 1 2 3\n orientation 0.1 0.2 0.3\n\
:bonedata\n begin\n  name a\n  direction 0 1 0\n  length 1\n  axis 0.5 0 0 XZY\n  dof rx ry rz\n end\n begin\n  name b\n  direction 1 0 0\n  length 0.5\n  dof rz\n end\n\
:hierarchy\n begin\n  root a\n  a b\n end\n";

const RADIAN_AMC: &str = ":RADIANS\n0\nroot 0.1 1 2 0.2 3 0.3\na 0.1 0.2 0.3\nb 1.5\n";

const SEEDS: &[(&str, &str)] = &[
    (PERSON_ASF, PERSON_AMC),
    (RADIAN_ASF, RADIAN_AMC),
    (PERSON_ASF, ":FULLY-SPECIFIED\n:DEGREES\n"),
];

/// Pieces of ASF/AMC grammar and awkward numbers to splice in.
const TOKENS: &[&str] = &[
    "\n",
    " ",
    "\t",
    "(",
    ")",
    "#",
    ":units\n",
    ":root\n",
    ":bonedata\n",
    ":hierarchy\n",
    "begin\n",
    "end\n",
    "name x\n",
    "direction 1 0 0\n",
    "length 1\n",
    "axis 0 0 0 XYZ\n",
    "axis 1 2 3 XXY\n",
    "dof rx ry rz\n",
    "dof tx l\n",
    "limits (-1 1)\n",
    "order TX TY TZ RX RY RZ\n",
    "order RX RX\n",
    "root lfemur\n",
    "lfemur lfemur\n",
    "1\n",
    "99999999999999999999\n",
    "root 1 2 3 4 5 6\n",
    "lfemur 1 2\n",
    "thorax 1 2 3 4\n",
    "ghost 1\n",
    ":RADIANS\n",
    ":DEGREES\n",
    "length 0\n",
    "length -1\n",
    "angle grad\n",
    "nan",
    "inf",
    "-1e39",
    "1e308",
    "1e-320",
    "-0",
    "0x10",
    "é",
    "\u{feff}",
];

#[derive(Clone, Debug)]
enum Mutation {
    Delete { at: usize, len: usize },
    Insert { at: usize, token: usize },
    Byte { at: usize, byte: u8 },
    Truncate { at: usize },
    DuplicateLine { at: usize },
}

fn mutation() -> impl Strategy<Value = (bool, Mutation)> {
    let m = prop_oneof![
        (any::<usize>(), 1..40_usize).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::Byte { at, byte }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        any::<usize>().prop_map(|at| Mutation::DuplicateLine { at }),
    ];
    (any::<bool>(), m)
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
    fn mutated_asf_amc_never_panics_and_round_trips(seed in 0..SEEDS.len(), mutations in vec(mutation(), 0..6)) {
        let (asf, amc) = SEEDS[seed];
        let (mut asf, mut amc) = (asf.as_bytes().to_vec(), amc.as_bytes().to_vec());
        for (on_asf, m) in &mutations {
            apply(if *on_asf { &mut asf } else { &mut amc }, m);
        }
        asf_check::check_pair(&asf, &amc);
    }
}

#[test]
fn seeds_import_and_round_trip() {
    for (asf, amc) in SEEDS {
        let file =
            inbetween_io::asf::parse_asf_amc(asf, "seed.asf", amc, "seed.amc", &Default::default())
                .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(file.clip.is_some(), amc.contains("root"));
        asf_check::assert_reimports(&file);
    }
}

#[test]
fn the_cargo_fuzz_input_splits_at_the_first_nul() {
    for (asf, amc) in SEEDS {
        let mut data = asf.as_bytes().to_vec();
        data.push(0);
        data.extend_from_slice(amc.as_bytes());
        asf_check::check_input(&data);
    }
    asf_check::check_input(b"");
    asf_check::check_input(b"\0\0\0");
}
