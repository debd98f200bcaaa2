//! Scenarios: the shipped files load and run; the Las Vegas pass shows the paper's result.

use griprace_agents::scenario::{Paths, Prepared, Scenario};

fn shipped(name: &str) -> Scenario {
    let path = format!(
        "{}/../tracks/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Scenario::load(std::path::Path::new(&path)).unwrap()
}

#[test]
fn lvms_outside_pass_on_the_oval() {
    let p = Prepared::new(shipped("lvms-outside-pass"), &Paths::default(), None).unwrap();
    for run in ["uniform", "gripmap"] {
        let r = p.run(run, &mut |_| {}).unwrap();
        let mut r2 = r.clone();
        r2.cars.clear();
        println!("{}", serde_json::to_string(&r2).unwrap());
        let ego = &r.cars[0];
        let def = &r.cars[1];
        for k in (0..ego.t.len()).step_by(10) {
            println!(
                "t {:.1} ego s {:.0} n {:.2} v {:.1} ut {:.2} ub {:.2} th {:.2} | def s {:.0} n {:.2} v {:.1}",
                ego.t[k],
                ego.s[k],
                ego.n[k],
                ego.speed[k],
                ego.utilisation_true[k],
                ego.utilisation_belief[k],
                ego.theta_true[k],
                def.s[k],
                def.n[k],
                def.speed[k]
            );
        }
    }
}
