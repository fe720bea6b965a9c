//! The deck's text for either engine: LIGGGHTS 3.8 or LAMMPS 2021 (they share most commands).
//!
//! Inputs: scene, layout, derived geometry and manifest (see [`super`]). Output: the deck.
//! Contact, per type pair, with γ_n of [`super::contact::gamma_n`]:
//! - LIGGGHTS: `pair_style gran model hooke/stiffness tangential history`, with `kn`, `kt`,
//!   `gamman` (LIGGGHTS multiplies it by m_eff: `absolute_damping off`), `gammat` = 0 and
//!   `coefficientFriction` as `fix property/global … peratomtypepair`; walls are
//!   `fix wall/gran … primitive` of the plough's type (so they take the grain–plough γ_n).
//! - LAMMPS: `pair_style granular`, `pair_coeff I J hooke k_n γ_n tangential linear_history k_t 0 μ
//!   damping mass_velocity` (η = m_eff γ_n; no tangential dashpot); walls are one
//!   `fix wall/gran granular` per grain type, with that type's grain–plough coefficients.
//!
//! Rotation suppressed: `fix nve` (no torque integration) instead of `fix nve/sphere`.
//! LIGGGHTS' random seeds must be primes above 10 000 ([`prime_seed`]); LAMMPS takes them too.

use super::contact::{AtomTypes, PLOUGH_MASS_RATIO, PairTable, gamma_n};
use super::{Derived, Engine, Layout, Manifest, PloughModel, num};
use crate::dump::contacts;
use crate::scene::{Scene, Units};
use std::fmt::Write;

/// The deck's text.
pub fn render(scene: &Scene, layout: &Layout, derived: &Derived, manifest: &Manifest) -> String {
    let mut out = String::new();
    let script = Script {
        scene,
        layout,
        derived,
        manifest,
        types: AtomTypes::of(scene),
    };
    script.header(&mut out);
    script.contact(&mut out);
    script.pour(&mut out);
    script.place_plough(&mut out);
    plough(&mut out, scene, derived, manifest);
    out
}

/// What the deck is written from; each section of the script is a method.
struct Script<'a> {
    scene: &'a Scene,
    layout: &'a Layout,
    derived: &'a Derived,
    manifest: &'a Manifest,
    types: AtomTypes,
}

impl Script<'_> {
    fn header(&self, out: &mut String) {
        let units = match self.scene.units {
            Units::Lj => "lj",
            Units::Si => "si",
        };
        let w = self.scene.plough.width;
        let h = num(self.derived.box_height);
        let l = num(self.layout.length);
        let (dim, boundary, procs, region) = if self.derived.slab {
            (3, "f p fm", "* 1 *", format!("0 {l} 0 {} 0 {h}", num(w)))
        } else {
            (2, "f fm p", "* * 1", format!("0 {l} 0 {h} -0.5 0.5"))
        };
        let lammps = self.manifest.engine == Engine::Lammps;
        let (style, comm) = if lammps {
            ("sphere", "comm_modify     vel yes")
        } else {
            ("granular", "communicate     single vel yes")
        };
        let _ = writeln!(
            out,
            "# {:?} deck written by espm-post deck from scene.toml (in this directory).\n\
         # Grain types {:?} (diameters {:?}), plough type {}; container length {l}, bed height {},\n\
         # tip from x = {} over {} at v_c = {}, dumps every {} steps.\n\
         # Run: {bin} -in {}   (MPI: mpirun -np N {bin} -in {} -var dumpname '{}')\n",
            self.manifest.engine,
            self.types.grain,
            self.scene.grains.diameters,
            self.types.plough,
            num(self.layout.bed_height),
            num(self.layout.tip_x0),
            num(self.layout.travel),
            num(self.scene.plough.speed),
            self.layout.dump_every,
            self.manifest.input,
            self.manifest.input,
            self.manifest.dump_pattern_per_rank,
            bin = self.manifest.engine.binary(),
        );
        let _ = writeln!(
            out,
            "variable        dumpname index {}\n\n\
         units           {units}\n\
         atom_style      {style}\n\
         atom_modify     map array\n\
         dimension       {dim}\n\
         boundary        {boundary}\n\
         newton          off\n\
         {comm}\n\
         processors      {procs}\n\n\
         region          box block {region} units box\n\
         create_box      {} box\n\
         neighbor        {} bin\n\
         neigh_modify    delay 0\n",
            self.manifest.dump_pattern,
            self.types.count,
            num(self.layout.skin),
        );
    }

    fn contact(&self, out: &mut String) {
        let g = &self.scene.grains;
        let n = self.types.count as usize;
        let uniform = |v: f64| PairTable {
            count: n,
            values: vec![v; n * n],
        };
        let gamma = gamma_n(self.scene, &self.types, self.derived.slab);
        let _ = writeln!(
            out,
            "# Hookean contact: F_n = k_n delta - m_eff gamma_n v_n, gamma_n = 2 zeta sqrt(k_n/m_eff) per\n\
         # type pair (e_n = {}), no tangential dashpot, Coulomb friction mu = {}.",
            num(g.restitution),
            num(g.friction)
        );
        match self.manifest.engine {
            Engine::Liggghts => {
                table(out, "kn", &uniform(g.kn));
                table(out, "kt", &uniform(g.kt));
                table(out, "gamman", &gamma);
                table(out, "gammat", &uniform(0.0));
                table(out, "coefficientFriction", &uniform(g.friction));
                let _ = writeln!(
                    out,
                    "pair_style      gran model hooke/stiffness tangential history\n\
                 pair_coeff      * *"
                );
                if self.manifest.contact_pattern.is_some() {
                    let _ = writeln!(
                        out,
                        "# Every contact: both positions, ids, the force on atom 1 (the plough's\n\
                     # force by side of the blade is summed from it; defined before the first run).\n\
                     compute         {} all pair/gran/local pos id force",
                        contacts::COMPUTE
                    );
                }
            }
            Engine::Lammps => {
                let _ = writeln!(
                    out,
                    "pair_style      granular\n\
                 pair_coeff      * * {}",
                    lammps_model(self.scene, 0.0)
                );
                let used: Vec<i64> = self
                    .types
                    .grain
                    .iter()
                    .copied()
                    .chain([self.types.plough])
                    .collect();
                for (k, &i) in used.iter().enumerate() {
                    for &j in &used[k..] {
                        let rate = gamma.get(i, j);
                        if rate > 0.0 {
                            let (a, b) = (i.min(j), i.max(j));
                            let _ = writeln!(
                                out,
                                "pair_coeff      {a} {b} {}",
                                lammps_model(self.scene, rate)
                            );
                        }
                    }
                }
            }
        }
        let _ = writeln!(out, "timestep        {}\n", num(self.scene.dt));
    }

    /// Container walls (x = 0, x = L, the floor) acting on the grains.
    fn walls(&self, out: &mut String) {
        let (vert, _) = axes(self.derived);
        let l = num(self.layout.length);
        match self.manifest.engine {
            Engine::Liggghts => {
                let wall = format!(
                    "wall/gran model hooke/stiffness tangential history primitive type {}",
                    self.types.plough
                );
                let _ = writeln!(
                    out,
                    "fix             wall_x0 grains {wall} xplane 0.0\n\
                 fix             wall_x1 grains {wall} xplane {l}\n\
                 fix             floor grains {wall} {vert}plane 0.0"
                );
            }
            Engine::Lammps => {
                let gamma = gamma_n(self.scene, &self.types, self.derived.slab);
                for &t in &self.types.grain {
                    let model = lammps_model(self.scene, gamma.get(t, self.types.plough));
                    let _ = writeln!(
                        out,
                        "group           grains_{t} type {t}\n\
                     fix             walls_x_{t} grains_{t} wall/gran granular {model} xplane 0.0 {l}\n\
                     fix             floor_{t} grains_{t} wall/gran granular {model} {vert}plane 0.0 NULL"
                    );
                }
            }
        }
    }

    fn pour(&self, out: &mut String) {
        let g = &self.scene.grains;
        let a = self.derived.spacing;
        let margin = 0.5 * self.scene.large_diameter() + self.derived.jitter;
        let x = format!("{} {}", num(margin), num(self.layout.length - margin));
        let v = format!("{} {}", num(margin), num(self.derived.fill_height));
        let (lattice, density, region, jitter) = if self.derived.slab {
            let y = format!(
                "{} {}",
                num(-0.25 * a),
                num(self.scene.plough.width - 0.5 * a)
            );
            let j = num(self.derived.jitter);
            (
                "sc",
                a.powi(-3),
                format!("{x} {y} {v}"),
                format!("{j} {j} {j}"),
            )
        } else {
            let j = num(self.derived.jitter);
            (
                "sq",
                a.powi(-2),
                format!("{x} {v} -0.5 0.5"),
                format!("{j} {j} 0.0"),
            )
        };
        let grain_list: Vec<String> = self.types.grain.iter().map(|t| t.to_string()).collect();
        let _ = writeln!(
            out,
            "# Pour: a loose lattice (spacing {}) of grains, each moved at random by up to {} and given a\n\
         # random velocity, falls under gravity and settles.\n\
         lattice         {lattice} {}\n\
         region          fill block {region} units box\n\
         create_atoms    {} region fill\n\
         displace_atoms  all random {jitter} {} units box",
            num(a),
            num(self.derived.jitter),
            num(density),
            self.types.grain[0],
            prime_seed(self.layout.seed, 0),
        );
        let mut left = 1.0;
        for (k, t) in self.types.grain.iter().enumerate().skip(1) {
            let share = (g.fractions[k] / left).min(1.0);
            left -= g.fractions[k];
            let _ = writeln!(
                out,
                "set             type {} type/fraction {t} {} {}",
                self.types.grain[0],
                num(share),
                prime_seed(self.layout.seed, k as u64)
            );
        }
        let _ = writeln!(out, "group           grains type {}", grain_list.join(" "));
        for (t, d) in self.types.grain.iter().zip(&g.diameters) {
            let _ = writeln!(out, "set             type {t} diameter {}", num(*d));
        }
        let speed = (self.scene.gravity * self.scene.large_diameter()).sqrt();
        let mut vel = Vec::new();
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            if !self.derived.slab && *axis == "z" {
                vel.push("NULL".to_string());
                continue;
            }
            let _ = writeln!(
                out,
                "variable        v{axis}0 atom {}*random(-1,1,{})",
                num(speed),
                prime_seed(self.layout.seed, 10 + k as u64)
            );
            vel.push(format!("v_v{axis}0"));
        }
        let gvec = if self.derived.slab {
            "0 0 -1"
        } else {
            "0 -1 0"
        };
        let integrator = if g.rotation { "nve/sphere" } else { "nve" };
        let _ = writeln!(
            out,
            "set             group grains {} {}\n\
         velocity        grains set {}\n\n\
         fix             gravity grains gravity {} vector {gvec}\n\
         fix             integrate grains {integrator}",
            density_keyword(self.manifest.engine, self.derived),
            num(g.density),
            vel.join(" "),
            num(self.scene.gravity),
        );
        self.walls(out);
        if !self.derived.slab {
            let _ = writeln!(out, "fix             twod all enforce2d");
        }
        let _ = writeln!(
            out,
            "\nthermo_style    custom step atoms ke cpu\n\
         thermo_modify   norm no lost warn\n\
         thermo          {}\n\
         run             {}\n",
            self.manifest.thermo_every, self.layout.settle_steps
        );
    }

    fn place_plough(&self, out: &mut String) {
        let p = &self.scene.plough;
        let vertical = if self.derived.slab { "z" } else { "y" };
        let _ = writeln!(
            out,
            "# The plough: discs of diameter {} at spacing {} from the tip back along the face\n\
         # (alpha = {} deg), the tip {} below the settled surface. The surface is measured from\n\
         # the grains, whatever their packing: twice the height of the centre of mass of the\n\
         # grains in the middle 80% of the container (the solid of a uniformly packed bed has\n\
         # its centroid at half its height; the built-in DEM's solid-fraction estimate agrees\n\
         # to about a grain radius). The tip is a constant, taken now, before grains under the\n\
         # blade are deleted.\n\
         region          bulk block {} {} INF INF INF INF units box\n\
         group           bulk region bulk\n\
         variable        surface equal 2*xcm(bulk,{vertical})\n\
         variable        tip_now equal v_surface-{}\n\
         variable        tip equal ${{tip_now}}\n\
         print           \"espm: bed surface ${{surface}}, tip ${{tip}}\"\n\
         group           bulk delete",
            num(self.derived.disc_diameter),
            num(self.derived.disc_spacing),
            num(p.angle_deg),
            num(p.depth),
            num(0.1 * self.layout.length),
            num(0.9 * self.layout.length),
            num(p.depth),
        );
        // The mesh model keeps only a marker at the tip; the plate does the ploughing.
        let mesh = self.manifest.plough_model == PloughModel::Mesh;
        let (discs, rows) = if mesh {
            (&self.derived.discs[..1], &self.derived.rows[..1])
        } else {
            (&self.derived.discs[..], &self.derived.rows[..])
        };
        for (dx, dv) in discs {
            for y in rows {
                let x = num(self.layout.tip_x0 + dx);
                let pos = if self.derived.slab {
                    format!("{x} {} {}", num(*y), num(*dv))
                } else {
                    format!("{x} {} 0.0", num(*dv))
                };
                let _ = writeln!(
                    out,
                    "create_atoms    {} single {pos} units box",
                    self.types.plough
                );
            }
        }
        let disc_mass = PLOUGH_MASS_RATIO
            * super::contact::grain_mass(
                self.scene.grains.density,
                self.scene.large_diameter(),
                self.derived.slab,
            );
        let disc_density = disc_mass
            / super::contact::grain_mass(1.0, self.derived.disc_diameter, self.derived.slab);
        let shift = if self.derived.slab {
            "0 0 ${tip}"
        } else {
            "0 ${tip} 0"
        };
        let _ = writeln!(
            out,
            "group           plough type {pt}\n\
         set             type {pt} diameter {}\n\
         set             type {pt} {} {}\n\
         displace_atoms  plough move {shift} units box\n\
         neigh_modify    exclude type {pt} {pt}",
            num(self.derived.disc_diameter),
            density_keyword(self.manifest.engine, self.derived),
            num(disc_density),
            pt = self.types.plough,
        );
        clear_under_blade(out, self.scene, self.layout, self.derived);
        if mesh {
            let stl = self
                .manifest
                .mesh_file
                .as_deref()
                .expect("mesh model has a file");
            let excludes: String = self
                .types
                .grain
                .iter()
                .map(|t| format!("neigh_modify    exclude type {} {t}\n", self.types.plough))
                .collect();
            let a = self.scene.plough.angle_deg.to_radians();
            let mark = MARKER_SIZE * self.scene.large_diameter();
            let (mark_d, mark_off) = (num(mark), num(2.0 * mark));
            let (mx, mv) = (-2.0 * mark * a.sin(), -2.0 * mark * a.cos());
            let mark_move = if self.derived.slab {
                format!("{} 0 {}", num(mx), num(mv))
            } else {
                format!("{} {} 0", num(mx), num(mv))
            };
            let _ = writeln!(
                out,
                "# Mesh model: one marker atom at the tip, touching nothing; the plate {stl} ploughs.\n\
             # The marker, of diameter {mark_d}, sits {mark_off} behind the plate's lower edge (on the\n\
             # plate itself its contact normal is undefined: NaN forces).\n\
             set             group plough diameter {mark_d}\n\
             displace_atoms  plough move {mark_move} units box\n\
             {excludes}\
             fix             plate all mesh/surface/stress file {stl} type {pt} move {shift}\n\
             fix             plate_wall grains wall/gran model hooke/stiffness tangential history mesh n_meshes 1 meshes plate",
                pt = self.types.plough,
            );
        }
        let _ = writeln!(out, "run             {}\n", self.layout.rest_steps);
    }
}

/// Axis names of the vertical and out-of-plane directions.
fn axes(derived: &Derived) -> (&'static str, &'static str) {
    if derived.slab { ("z", "y") } else { ("y", "z") }
}

pub(super) fn table(out: &mut String, property: &str, t: &PairTable) {
    let values: Vec<String> = t.values.iter().map(|v| num(*v)).collect();
    let _ = writeln!(
        out,
        "fix             {property} all property/global {property} peratomtypepair {} {}",
        t.count,
        values.join(" ")
    );
}

/// LAMMPS `granular` model words for damping rate γ_n (η = m_eff γ_n with `mass_velocity`).
fn lammps_model(scene: &Scene, gamma: f64) -> String {
    let g = &scene.grains;
    format!(
        "hooke {} {} tangential linear_history {} 0.0 {} damping mass_velocity",
        num(g.kn),
        num(gamma),
        num(g.kt),
        num(g.friction)
    )
}

/// The smallest prime ≥ 10 007 + 2·k·seed-spread: LIGGGHTS accepts only primes above 10 000.
pub fn prime_seed(seed: u64, k: u64) -> u64 {
    let is_prime = |n: u64| {
        n >= 2
            && (2..)
                .take_while(|d| d * d <= n)
                .all(|d| !n.is_multiple_of(d))
    };
    let start = 10_007 + (seed % 100_000) * 97 + k * 1_009;
    (start..)
        .find(|n| is_prime(*n))
        .expect("primes are unbounded")
}

/// Diameter of the mesh model's tip marker over d_max; it sits two diameters behind the plate.
pub const MARKER_SIZE: f64 = 1.0e-3;

/// Deletes the grains that touch the blade: centre within r_max + r_disc of the segment of disc
/// centres. (Not `delete_atoms overlap`: LAMMPS deletes either atom of a pair, plough discs too.)
fn clear_under_blade(out: &mut String, scene: &Scene, layout: &Layout, derived: &Derived) {
    let (vert, _) = axes(derived);
    let a = scene.plough.angle_deg.to_radians();
    let (tx, tv) = (-a.cos(), a.sin());
    let last = derived.disc_spacing * (derived.discs.len() - 1) as f64;
    let cut = 0.5 * scene.large_diameter() + 0.5 * derived.disc_diameter;
    let x0 = num(layout.tip_x0);
    let _ = writeln!(
        out,
        "variable        blade_s atom (x-{x0})*{}+({vert}-v_tip)*{}\n\
         variable        blade_c atom v_blade_s*(v_blade_s>0)*(v_blade_s<{last})+{last}*(v_blade_s>={last})\n\
         variable        blade_d2 atom (x-{x0}-v_blade_c*{})^2+({vert}-v_tip-v_blade_c*{})^2\n\
         variable        under atom \"v_blade_d2<{}\"\n\
         group           under variable under\n\
         group           under_grains intersect under grains\n\
         delete_atoms    group under_grains",
        num(tx),
        num(tv),
        num(tx),
        num(tv),
        num(cut * cut),
        last = num(last),
    );
}

fn plough(out: &mut String, scene: &Scene, derived: &Derived, manifest: &Manifest) {
    let (vert, _) = axes(derived);
    let e = manifest.dump_every;
    let v = num(scene.plough.speed);
    let (force, sum) = match manifest.plough_model {
        PloughModel::Particles => (
            format!("compute         plough_force plough reduce sum fx f{vert}\n"),
            "c_plough_force[1] c_plough_force[2]".to_string(),
        ),
        PloughModel::Mesh => {
            let i = if derived.slab { 3 } else { 2 };
            (String::new(), format!("f_plate[1] f_plate[{i}]"))
        }
    };
    let mover = match manifest.plough_model {
        PloughModel::Particles => String::new(),
        PloughModel::Mesh => {
            format!("fix             plate_move all move/mesh mesh plate linear {v} 0.0 0.0\n")
        }
    };
    let contact_dump = match &manifest.contact_pattern {
        Some(pattern) => {
            let cols: Vec<String> = (1..=contacts::COLUMNS)
                .map(|k| format!("c_{}[{k}]", contacts::COMPUTE))
                .collect();
            format!(
                "dump            contacts all local {e} {pattern} {}\n",
                cols.join(" ")
            )
        }
        None => String::new(),
    };
    let _ = writeln!(
        out,
        "# Ploughing: the force on the plough (x, vertical), each line the mean over the {e} steps\n\
         # ending at its step; one dump file per output step. Steps (and time) count from 0 here.\n\
         reset_timestep  0\n\
         {force}\
         fix             plough_force_out all ave/time 1 {e} {e} {sum} file {}\n\
         fix             plough_move plough move linear {v} 0.0 0.0\n\
         {mover}\
         dump            frames all custom {e} ${{dumpname}} id type x y z vx vy vz fx fy fz radius\n\
         dump_modify     frames {}\n\
         {contact_dump}\
         run             {}",
        manifest.force_file,
        dump_format(manifest.engine),
        manifest.plough_steps,
    );
}

/// `set … density` gives a sphere's mass in LAMMPS even in 2D; `density/disc` gives ρπr².
/// LIGGGHTS' `density` gives ρπr² in 2D.
fn density_keyword(engine: Engine, derived: &Derived) -> &'static str {
    if engine == Engine::Lammps && !derived.slab {
        "density/disc"
    } else {
        "density"
    }
}

/// Nine significant digits for every float column (default is six: 1e-4 at x ≈ 50).
fn dump_format(engine: Engine) -> String {
    match engine {
        // LIGGGHTS takes one format for the whole line.
        Engine::Liggghts => format!("format \"%d %d{}\"", " %.9g".repeat(10)),
        Engine::Lammps => "format float %.9g".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_primes_above_10000() {
        for seed in [0, 1, 7, 123_456_789] {
            for k in 0..12 {
                let p = prime_seed(seed, k);
                assert!(
                    p > 10_000
                        && (2..p)
                            .take_while(|d| d * d <= p)
                            .all(|d| !p.is_multiple_of(d))
                );
            }
        }
        assert_eq!(prime_seed(0, 0), 10_007);
        assert_ne!(prime_seed(1, 0), prime_seed(1, 1));
    }
}
