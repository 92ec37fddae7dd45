//! Run a scene file and print summaries: `cargo run --release --example sim_scene -- FILE [watch]`.
//! With `watch`, every event is checked for overlaps (slow).
use frostbed::sim::{Engine, EventInfo, Observer, Scene, SinkError, Summary};

struct Print {
    watch: bool,
    worst: f64,
}

impl Observer for Print {
    fn summary(&mut self, s: &Summary) -> Result<(), SinkError> {
        println!(
            "t {:10.3} coll {:12} T {:.5} KE {:.6e} PE {:.6e} E {:.12e} overlap {:.2e}",
            s.t,
            s.collisions,
            s.temperature,
            s.kinetic_energy,
            s.potential_energy,
            s.kinetic_energy + s.rotational_energy + s.potential_energy,
            self.worst
        );
        Ok(())
    }
    fn wants_events(&self) -> bool {
        self.watch
    }
    fn event(&mut self, e: &Engine, info: &EventInfo) -> Result<(), SinkError> {
        let o = e
            .overlap_near(info.i)
            .max(info.j.map_or(0.0, |j| e.overlap_near(j)));
        if o > 1e-9 && o > self.worst {
            println!("overlap {o:e} at {info:?}");
        }
        self.worst = self.worst.max(o);
        let ce = e.cell_error(info.i);
        if ce > 1e-12 {
            println!(
                "cell error {ce:e} at {info:?} state {:?} {}",
                e.state_now()[info.i],
                e.debug_cell(info.i)
            );
            std::process::exit(1);
        }
        Ok(())
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&a[1]).expect("scene file");
    let scene = Scene::from_toml(&text).expect("scene parses");
    let mut e = Engine::new(&scene).expect("engine");
    let mut p = Print {
        watch: a.get(2).is_some_and(|s| s == "watch"),
        worst: 0.0,
    };
    let t0 = std::time::Instant::now();
    e.run(&mut p).expect("run");
    println!("{:?} in {:.2} s", e.counters(), t0.elapsed().as_secs_f64());
}
