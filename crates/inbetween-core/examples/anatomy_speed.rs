//! How long `Anatomy::analyse` takes on the 100-joint CC_Base fixture (and the body-map path):
//! medians of 1000 runs. `cargo run -p inbetween-core --example anatomy_speed`.

use std::time::Instant;

use inbetween_core::anatomy::Anatomy;
use inbetween_core::body_map::BodyMap;
use inbetween_core::fixtures::zoo;

fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[runs / 2]
}

fn main() {
    let s = zoo::cc_base(true);
    let a = Anatomy::analyse(&s).expect("CC_Base reads");
    let map = BodyMap::from_anatomy(&s, &a);
    let analyse = median_ms(1000, || {
        std::hint::black_box(Anatomy::analyse(std::hint::black_box(&s)).ok());
    });
    let from_map = median_ms(1000, || {
        std::hint::black_box(Anatomy::from_body_map(&s, std::hint::black_box(&map)).ok());
    });
    println!(
        "anatomy of CC_Base ({} joints): analyse {analyse:.3} ms, from a body map {from_map:.3} ms (medians of 1000; target < 1 ms)",
        s.len()
    );
    for (name, s) in zoo::all() {
        let ms = median_ms(200, || {
            std::hint::black_box(Anatomy::analyse(&s).ok());
        });
        println!("  {name:<36} {:>3} joints {ms:.3} ms", s.len());
    }
}
