//! Quick manual run: `cargo run --release --example sim_quick -- N MU T PROD`.
use frostbed::sim::{Engine, NullObserver, Scene};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).map_or(1000, |s| s.parse().unwrap());
    let mu: f64 = a.get(2).map_or(40.0, |s| s.parse().unwrap());
    let t: f64 = a.get(3).map_or(2.6, |s| s.parse().unwrap());
    let prod: f64 = a.get(4).map_or(10.0, |s| s.parse().unwrap());
    let text = format!(
        "seed = 1\n[system]\nn = {n}\nmu = {mu}\n[initial]\ntemperature = {t}\n[run]\nproduction = {prod}\nsample_interval = {prod}\n"
    );
    let scene = Scene::from_toml(&text).unwrap();
    let mut e = Engine::new(&scene).unwrap();
    let (k0, r0, p0) = e.energies();
    let t0 = std::time::Instant::now();
    e.run(&mut NullObserver).unwrap();
    let dt = t0.elapsed().as_secs_f64();
    let cpu: f64 = std::fs::read_to_string("/proc/thread-self/schedstat")
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .parse::<f64>()
        .unwrap()
        * 1e-9;
    println!("wall {dt:.3} cpu {cpu:.3}");
    let dt = cpu;
    let (k1, r1, p1) = e.energies();
    let c = e.counters();
    println!("{c:?}");
    println!(
        "secs {dt:.3} coll/s {:.3e} events/s {:.3e} E0 {} E1 {} rel {:.3e} overlap {:.3e} pen {:.3e} T {}",
        c.collisions as f64 / dt,
        c.events as f64 / dt,
        k0 + r0 + p0,
        k1 + r1 + p1,
        ((k1 + r1 + p1) - (k0 + r0 + p0)) / (k0 + r0 + p0),
        e.max_overlap(),
        e.max_boundary_penetration(),
        k1 / n as f64
    );
    println!("heap bytes/disk {:.1}", e.heap_bytes() as f64 / n as f64);
}
