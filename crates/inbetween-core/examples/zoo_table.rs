//! Prints the skeleton zoo as a Markdown table (convention | joints | spine | hands | feet |
//! left out): `cargo run -p inbetween-core --example zoo_table`.

use inbetween_core::anatomy::{Anatomy, Limb};
use inbetween_core::fixtures::zoo;

fn main() {
    println!(
        "| convention | joints (valid) | spine (hips → head) | hands | feet (ankle / toe) | left out |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, s) in zoo::all() {
        let a = match Anatomy::analyse(&s) {
            Ok(a) => a,
            Err(e) => {
                println!("| {name} | {} | not read: {e} | | | |", s.len());
                continue;
            }
        };
        let n = |j: usize| format!("`{}`", s.joint(j).name);
        let from = a
            .spine_chain
            .iter()
            .position(|&j| j == a.pelvis)
            .unwrap_or(0);
        let spine: Vec<String> = a.spine_chain[from..].iter().map(|&j| n(j)).collect();
        let leg = |l: Limb| {
            l.tip
                .map_or_else(|| n(l.end), |t| format!("{} / {}", n(l.end), n(t)))
        };
        let (mut helpers, mut cut) = (Vec::new(), 0);
        for &j in &a.outside {
            if a.group[j].is_none() {
                helpers.push(n(j));
            } else {
                cut += 1;
            }
        }
        let shown: Vec<String> = helpers.iter().take(6).cloned().collect();
        let more = helpers.len().saturating_sub(shown.len());
        let mut left_out = format!("{} joint(s)", a.outside.len());
        if !shown.is_empty() {
            left_out += &format!(
                ": outside the body {}{}",
                shown.join(", "),
                if more > 0 {
                    format!(" and {more} more")
                } else {
                    String::new()
                }
            );
        }
        if cut > 0 {
            left_out += &format!("; {cut} finger/face/toe/tip joint(s) carried, not sampled");
        }
        println!(
            "| {name} | {} ({}) | {} | {} / {} | {} · {} | {left_out} |",
            s.len(),
            a.valid_joints().len(),
            spine.join(" → "),
            n(a.end_effectors.left_hand),
            n(a.end_effectors.right_hand),
            leg(a.limbs.left_leg),
            leg(a.limbs.right_leg),
        );
    }
}
