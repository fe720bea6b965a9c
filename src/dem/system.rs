//! Narrow phase and integration: the state of every disc, the contact forces gathered per
//! body, and one velocity-Verlet step.
//!
//! Inputs: [`Body`]s (grains, and driven discs moved at constant velocity: the plough, or a
//! rough base at rest), planar [`Wall`]s, a [`Config`] (contact law of `law.rs`, density,
//! gravity vector g (−g ŷ for the plough scene, g (sin θ, −cos θ) on an incline), Δt,
//! rotation, skin, sleeping, an optional period in x). Output per step n: positions x^n,
//! velocities v^n, forces f^n (contact forces plus the weight m g for grains; contact forces
//! only for driven discs) and the per-body normal-force sum Σ_j F_n,ij used by the pressure of
//! eq. 5.7.
//!
//! Periodic in x (period L): pair separations take the nearest image, and positions are
//! wrapped into [0, L) at each neighbour-list build (between builds they may stray by at most
//! half the skin, which [`System::pos`] undoes).
//!
//! Integration is LAMMPS' velocity Verlet (forces see x^{n+1} and v^{n+½}), in two phases
//! per step over the current buffer (x^n, v^{n−½}), run by a team of threads (`team.rs`)
//! spawned once per [`System::run`]; each phase's bodies are cut into contiguous chunks (the
//! members' shares of about equal expected cost, cut again at each list build), which any
//! member may compute. Phase A: each contact is computed once,
//! by the body whose (half) neighbour row lists it, which writes the pair's force for its
//! partner at the pair's place in the transposed list and sums its own pairs, walls and
//! weight. Phase B, once every chunk of phase A is done: each body adds the reactions of the
//! pairs its partners own, read in a row in the fixed order of the transposed list, and
//! writes v^{n+½} = v^{n−½} + Δt a^n and x^{n+1} = x^n + Δt v^{n+½} into the other buffer
//! (with sleeping, a third phase first marks the sleepers a moving body touches). The
//! member completing a phase's last chunk does the serial work after it (the rebuild test).
//! List builds run on the same team: serially, the positions sorted into cells; each chunk's
//! rows; serially, the rows joined. A chunk writes only its own bodies' state, nothing is
//! scattered and every sum has a
//! fixed order, so results depend neither on the thread count nor on who computes a chunk. Discs have mass ρπr² and
//! moment of inertia m r²/2; driven discs have infinite mass (m_eff = m of the grain they
//! touch), feel no gravity and no walls.
//! Without rotation, no angular velocity is stored or integrated.

use super::DemError;
use super::law::{ContactLaw, Kinematics, contact};
use super::neighbours::{BuildInput, Cells, NeighbourList, Reaction, Rows};
use super::team::{self, Raw, SerialCell};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// A half-plane wall: bodies live on the side `normal` points to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// A point on the wall line.
    pub origin: [f64; 2],
    /// Unit normal into the domain.
    pub normal: [f64; 2],
}

/// One disc as handed to or taken from a [`System`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    pub id: u64,
    /// Atom type written to dumps.
    pub kind: i64,
    pub radius: f64,
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    /// Moved at constant `vel` whatever the forces (a plough disc).
    pub driven: bool,
}

/// Sleeping: a grain slower than `speed` for `steps` consecutive steps stops being integrated
/// (its velocity is zeroed and its forces frozen) until a moving body touches it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SleepRule {
    pub speed: f64,
    pub steps: u32,
}

/// Everything but the bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    pub law: ContactLaw,
    /// Grain density (mass per area): m = ρ π r².
    pub density: f64,
    /// Gravity vector g (acceleration): [0, −g] for the plough scene.
    pub gravity: [f64; 2],
    /// Period L of a periodic x axis (bodies live in [0, L)); `None`: no periodicity.
    pub period: Option<f64>,
    pub dt: f64,
    pub rotation: bool,
    pub walls: Vec<Wall>,
    /// Verlet skin (length).
    pub skin: f64,
    pub sleep: Option<SleepRule>,
}

/// One touching pair at step n, as [`System::contacts`] lists it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairContact {
    /// The owner of the pair (its force is `force`).
    pub i: usize,
    /// The partner (it feels −`force`).
    pub j: usize,
    /// Force of j on i (normal and tangential parts).
    pub force: [f64; 2],
    /// Normal force F_n (positive in compression).
    pub normal: f64,
    /// l = x_i − x_j.
    pub branch: [f64; 2],
}

/// Position and velocity of one body in one buffer: what a partner's contact reads, 32
/// bytes on their own (two bodies a cache line, none across two).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(32))]
struct Dyn {
    x: [f64; 2],
    /// v^{n−½} (or v⁰ before the first step).
    v: [f64; 2],
}

/// The rest of one body's dynamic state in one buffer, apart from [`Dyn`] (read only with
/// rotation or sleeping).
#[derive(Debug, Clone, Copy, Default)]
struct Aux {
    /// ω^{n−½}; stays 0 without rotation.
    w: f64,
    asleep: bool,
}

/// One buffer of the dynamic state: the bodies' [`Dyn`] and [`Aux`], and (sleeping only)
/// whether each body [`stirs`].
#[derive(Debug, Clone, Copy)]
struct Buf {
    dy: Raw<Dyn>,
    aux: Raw<Aux>,
    stir: Raw<bool>,
}

/// Whether a body wakes a sleeping one it touches: it is awake, and driven or at least as fast
/// as the sleep speed (false without sleeping).
fn stirs(rule: Option<&SleepRule>, driven: bool, v: [f64; 2], asleep: bool) -> bool {
    rule.is_some_and(|r| !asleep && (driven || v[0].powi(2) + v[1].powi(2) >= r.speed * r.speed))
}

/// What the force pass leaves per body for step n.
#[derive(Debug, Clone, Copy, Default)]
struct Load {
    f: [f64; 2],
    /// Σ over contacts of the normal force.
    pn: f64,
    v_now: [f64; 2],
    w_now: f64,
    /// Consecutive steps below the sleep speed.
    still: u32,
}

/// Energies at the current step (for verification).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    pub gravitational: f64,
    /// ½k_nδ² + ½k_tξ² over all contacts (pairs and walls).
    pub elastic: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravitational + self.elastic
    }
}

/// Per-body constants.
#[derive(Debug, Clone)]
struct Props {
    id: Vec<u64>,
    kind: Vec<i64>,
    radius: Vec<f64>,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    /// Mass of a grain, 0 for a driven disc (it feels no gravity).
    gmass: Vec<f64>,
    driven: Vec<bool>,
}

/// A 2D DEM system at step n, forces of step n known.
#[derive(Debug, Clone)]
pub struct System {
    cfg: Config,
    props: Props,
    cur: Vec<Dyn>,
    nxt: Vec<Dyn>,
    cur_aux: Vec<Aux>,
    nxt_aux: Vec<Aux>,
    cur_stir: Vec<bool>,
    nxt_stir: Vec<bool>,
    load: Vec<Load>,
    list: NeighbourList,
    /// Per list entry: the tangential history ξ (0 without friction).
    xi: Vec<f64>,
    /// Per place in the transposed list: the pair's force of the last pass, for the partner.
    react: Vec<Reaction>,
    /// Per chunk: the rows it found at the last list build.
    rows: Vec<Rows>,
    /// Positions at the last list build.
    pos: Vec<[f64; 2]>,
    /// Per body: its own pairs', walls' and weight's forces (phase A of a pass).
    partial: Vec<Partial>,
    /// Per body: whether it takes part in the step (sleeping only).
    awake: Vec<bool>,
    /// Per body, the walls it may touch before the next list build (a bit per wall).
    near_walls: Vec<u64>,
    /// Tangential history per body and wall (n × max(walls, 1)), used only with friction.
    wall_xi: Vec<f64>,
    step: u64,
    rebuild: bool,
    rebuilds: u64,
}

impl System {
    /// A system at step 0 with the forces of its initial state.
    pub fn new(cfg: Config, bodies: &[Body]) -> Result<System, DemError> {
        for b in bodies {
            let finite = b.pos.iter().chain(&b.vel).all(|v| v.is_finite());
            if !(finite && b.radius.is_finite() && b.radius > 0.0) {
                return Err(DemError::BadBody { id: b.id });
            }
        }
        if let Some(l) = cfg.period {
            let r_max = bodies.iter().map(|b| b.radius).fold(0.0, f64::max);
            let cut = 2.0 * r_max + cfg.skin;
            if !(l.is_finite() && l > 2.0 * cut) {
                return Err(DemError::Setting {
                    key: "dem.bed_length".into(),
                    message: format!(
                        "the period {l} must exceed twice the neighbour cut-off {cut:.4} \
                         (2 r_max + skin)"
                    ),
                });
            }
        }
        if cfg.walls.len() > 64 {
            return Err(DemError::Setting {
                key: "walls".into(),
                message: format!("{} walls; at most 64 are supported", cfg.walls.len()),
            });
        }
        let props = Props::new(&cfg, bodies);
        let cur: Vec<Dyn> = bodies.iter().map(|b| Dyn { x: b.pos, v: b.vel }).collect();
        let n = bodies.len();
        let stir: Vec<bool> = bodies
            .iter()
            .map(|b| stirs(cfg.sleep.as_ref(), b.driven, b.vel, false))
            .collect();
        let mut sys = System {
            wall_xi: vec![0.0; n * cfg.walls.len().max(1)],
            cfg,
            props,
            nxt: cur.clone(),
            cur_aux: vec![Aux::default(); n],
            nxt_aux: vec![Aux::default(); n],
            nxt_stir: stir.clone(),
            cur_stir: stir,
            cur,
            load: vec![Load::default(); n],
            list: NeighbourList::default(),
            xi: Vec::new(),
            react: Vec::new(),
            rows: Vec::new(),
            pos: Vec::with_capacity(n),
            near_walls: vec![0; n],
            partial: vec![Partial::default(); n],
            awake: vec![true; n],
            step: 0,
            rebuild: true,
            rebuilds: 0,
        };
        sys.passes(0, 1)?;
        Ok(sys)
    }

    /// Advances by one step (a [`System::run`] of one step: prefer `run` for many).
    pub fn step(&mut self) -> Result<(), DemError> {
        self.run(1)
    }

    /// Advances by `steps` steps on a team of threads spawned once for the call (see
    /// `team.rs`; with one thread in the caller's pool, or a small system, on the caller
    /// alone).
    pub fn run(&mut self, steps: u64) -> Result<(), DemError> {
        self.passes(1, steps)
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }
    pub fn len(&self) -> usize {
        self.cur.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cur.is_empty()
    }
    /// The current step n.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// t = n Δt.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.cfg.dt
    }
    /// Neighbour-list builds so far.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }
    pub fn id(&self, i: usize) -> u64 {
        self.props.id[i]
    }
    pub fn kind(&self, i: usize) -> i64 {
        self.props.kind[i]
    }
    pub fn radius(&self, i: usize) -> f64 {
        self.props.radius[i]
    }
    pub fn driven(&self, i: usize) -> bool {
        self.props.driven[i]
    }
    /// Mass (∞ for a driven disc).
    pub fn mass(&self, i: usize) -> f64 {
        1.0 / self.props.inv_mass[i]
    }
    /// x^n (x wrapped into [0, L) when periodic).
    pub fn pos(&self, i: usize) -> [f64; 2] {
        let x = self.cur[i].x;
        match self.cfg.period {
            Some(l) => [x[0].rem_euclid(l), x[1]],
            None => x,
        }
    }
    /// v^n.
    pub fn vel(&self, i: usize) -> [f64; 2] {
        self.load[i].v_now
    }
    /// ω^n (0 without rotation).
    pub fn omega(&self, i: usize) -> f64 {
        self.load[i].w_now
    }
    /// f^n: contact forces, plus the weight for grains.
    pub fn force(&self, i: usize) -> [f64; 2] {
        self.load[i].f
    }
    /// Eq. 5.7 in 2D: Σ_j F_n,ij / (2π r_i), contacts with grains, walls and plough alike.
    pub fn pressure(&self, i: usize) -> f64 {
        self.load[i].pn / (2.0 * std::f64::consts::PI * self.props.radius[i])
    }
    /// Whether body i is asleep at step n.
    pub fn asleep(&self, i: usize) -> bool {
        self.cur_aux[i].asleep
    }
    /// Sum of f^n over the driven discs: the force of the grains on the plough.
    pub fn driven_force(&self) -> [f64; 2] {
        let mut f = [0.0; 2];
        for i in (0..self.len()).filter(|&i| self.props.driven[i]) {
            f[0] += self.load[i].f[0];
            f[1] += self.load[i].f[1];
        }
        f
    }

    /// The pair contacts at step n (planar walls are not pairs and are left out): for each
    /// touching pair (i, j), i the pair's owner, the force of j on i and the branch vector
    /// l = x_i − x_j (the nearest image when periodic). The contact stress (Love–Weber)
    /// σ_ab = −(1/A) Σ f_a l_b is built from these (`calibrate::stress`).
    pub fn contacts(&self) -> Vec<PairContact> {
        let l = &self.list;
        let mut out = Vec::new();
        for i in 0..self.len().min(l.start.len().saturating_sub(1)) {
            for e in l.start[i]..l.start[i + 1] {
                let pc = &l.pair[e];
                let j = pc.j as usize;
                let (a, b) = (self.cur[i].x, self.cur[j].x);
                let l = [nearest(a[0] - b[0], self.cfg.period), a[1] - b[1]];
                if l[0] * l[0] + l[1] * l[1] < pc.rs * pc.rs {
                    let q = &self.react[self.list.t_pos[e] as usize];
                    out.push(PairContact {
                        i,
                        j,
                        force: q.f,
                        normal: q.normal,
                        branch: l,
                    });
                }
            }
        }
        out
    }

    /// The contacts between a driven disc and a grain at step n, each as (disc, grain, the
    /// force of the grain on the disc): the very pair forces of the step, so that their sum
    /// is [`System::driven_force`] (driven discs feel no gravity, no walls and no other
    /// driven disc) up to the order of the additions.
    pub fn driven_contacts(&self) -> Vec<(usize, usize, [f64; 2])> {
        let driven = &self.props.driven;
        self.contacts()
            .into_iter()
            .filter(|c| driven[c.i] != driven[c.j])
            .map(|c| match driven[c.i] {
                true => (c.i, c.j, c.force),
                false => (c.j, c.i, [-c.force[0], -c.force[1]]),
            })
            .collect()
    }

    /// Sets body i's velocity from step n on: a driven disc moves at `vel` from now (a servo
    /// wall); a grain starts the next step from it (an initial velocity profile).
    pub fn set_velocity(&mut self, i: usize, vel: [f64; 2]) {
        // The next pass starts from `nxt` (x^{n+1}, v^{n+½}); `cur` and `load` are step n's.
        self.nxt[i].v = vel;
        self.cur[i].v = vel;
        self.load[i].v_now = vel;
        let (rule, driven) = (self.cfg.sleep.as_ref(), self.props.driven[i]);
        self.nxt_stir[i] = stirs(rule, driven, vel, self.nxt_aux[i].asleep);
        self.cur_stir[i] = stirs(rule, driven, vel, self.cur_aux[i].asleep);
    }

    /// The bodies at step n (positions x^n, velocities v^n).
    pub fn bodies(&self) -> Vec<Body> {
        (0..self.len())
            .map(|i| Body {
                id: self.props.id[i],
                kind: self.props.kind[i],
                radius: self.props.radius[i],
                pos: self.pos(i),
                vel: self.load[i].v_now,
                driven: self.props.driven[i],
            })
            .collect()
    }

    /// Kinetic, gravitational (−m g·x, taken at the unwrapped x between list builds) and
    /// elastic energy at step n.
    pub fn energy(&self) -> Energy {
        let (p, law) = (&self.props, &self.cfg.law);
        let mut e = Energy {
            kinetic: 0.0,
            gravitational: 0.0,
            elastic: 0.0,
        };
        for i in (0..self.len()).filter(|&i| !p.driven[i]) {
            let (v, m) = (self.load[i].v_now, 1.0 / p.inv_mass[i]);
            e.kinetic += 0.5 * m * (v[0] * v[0] + v[1] * v[1]);
            if self.cfg.rotation {
                e.kinetic += 0.5 * self.load[i].w_now.powi(2) / p.inv_inertia[i];
            }
            let (g, x) = (self.cfg.gravity, self.cur[i].x);
            e.gravitational -= p.gmass[i] * (g[0] * x[0] + g[1] * x[1]);
            for (w, wall) in self.cfg.walls.iter().enumerate() {
                let d = wall_distance(wall, self.cur[i].x);
                if d < p.radius[i] {
                    e.elastic += 0.5 * law.kn * (p.radius[i] - d).powi(2);
                    if law.has_friction() {
                        e.elastic += 0.5
                            * law.kt
                            * self.wall_xi[i * self.cfg.walls.len().max(1) + w].powi(2);
                    }
                }
            }
        }
        for i in 0..self.len() {
            for e_idx in self.list.start[i]..self.list.start[i + 1] {
                let j = self.list.nbr[e_idx] as usize;
                let (a, b) = (self.cur[i].x, self.cur[j].x);
                let d = nearest(a[0] - b[0], self.cfg.period).hypot(a[1] - b[1]);
                let rs = p.radius[i] + p.radius[j];
                if d < rs {
                    e.elastic += 0.5 * law.kn * (rs - d).powi(2);
                    if law.has_friction() {
                        e.elastic += 0.5 * law.kt * self.xi[e_idx].powi(2);
                    }
                }
            }
        }
        e
    }

    /// Bodies per team member: `rayon::current_num_threads()` members (the caller's pool),
    /// fewer when a member would get under [`MIN_BODIES_PER_MEMBER`] bodies.
    fn team_size(&self) -> usize {
        rayon::current_num_threads()
            .min(self.len() / MIN_BODIES_PER_MEMBER)
            .max(1)
    }

    /// Passes `first..first + count` on one team (pass 0: the setup pass with a half kick,
    /// forces of the initial state; pass k ≥ 1: step n₀ + k), pass k reading buffer k mod 2
    /// (`cur` being buffer 0 at the call) and writing the other.
    fn passes(&mut self, first: u64, count: u64) -> Result<(), DemError> {
        let friction = self.cfg.law.has_friction();
        let rotation = self.cfg.rotation;
        let sleep = self.cfg.sleep.is_some();
        match (friction, rotation, sleep) {
            (false, false, false) => self.passes_with::<false, false, false>(first, count),
            (false, false, true) => self.passes_with::<false, false, true>(first, count),
            (false, true, false) => self.passes_with::<false, true, false>(first, count),
            (false, true, true) => self.passes_with::<false, true, true>(first, count),
            (true, false, false) => self.passes_with::<true, false, false>(first, count),
            (true, false, true) => self.passes_with::<true, false, true>(first, count),
            (true, true, false) => self.passes_with::<true, true, false>(first, count),
            (true, true, true) => self.passes_with::<true, true, true>(first, count),
        }
    }

    /// [`System::passes`] for one combination of friction, rotation and sleeping: the team
    /// runs, then the outcome of its serial work (the last pass reached, the rebuild flag,
    /// the builds done, a build's error) is taken back into the system.
    fn passes_with<const F: bool, const R: bool, const S: bool>(
        &mut self,
        first: u64,
        count: u64,
    ) -> Result<(), DemError> {
        if count == 0 {
            return Ok(());
        }
        let size = self.team_size();
        let chunks = size * team::CHUNKS_PER_MEMBER;
        self.rows.resize_with(chunks, Rows::default);
        let (xi_raw, react_raw) = (Raw::of(&mut self.xi), Raw::of(&mut self.react));
        let mut built = Built {
            bounds: chunk_bounds(&self.list, self.cur.len(), size),
            list: &mut self.list,
            xi: &mut self.xi,
            xi_raw,
            react: &mut self.react,
            react_raw,
            pos: &mut self.pos,
            cells: None,
            rebuilds: 0,
            error: None,
            at: At {
                pass: first,
                end: first + count,
                stage: Stage::Start,
                rebuild: self.rebuild,
                step0: self.step,
            },
        };
        let shared = Shared {
            cfg: &self.cfg,
            props: &self.props,
            bufs: [
                Buf {
                    dy: Raw::of(&mut self.cur),
                    aux: Raw::of(&mut self.cur_aux),
                    stir: Raw::of(&mut self.cur_stir),
                },
                Buf {
                    dy: Raw::of(&mut self.nxt),
                    aux: Raw::of(&mut self.nxt_aux),
                    stir: Raw::of(&mut self.nxt_stir),
                },
            ],
            load: Raw::of(&mut self.load),
            partial: Raw::of(&mut self.partial),
            awake: Raw::of(&mut self.awake),
            near_walls: Raw::of(&mut self.near_walls),
            wall_xi: Raw::of(&mut self.wall_xi),
            rows: Raw::of(&mut self.rows),
            moved: (0..chunks).map(|_| AtomicU64::new(0)).collect(),
            still: (0..chunks).map(|_| AtomicBool::new(false)).collect(),
            chunks,
            built: SerialCell::new(&mut built),
        };
        team::run(
            size,
            |c| shared.chunk::<F, R, S>(c),
            || shared.advance::<S>(),
        );
        drop(shared);
        let (error, rebuilds, at) = (built.error.take(), built.rebuilds, built.at);
        self.rebuilds += rebuilds;
        self.rebuild = at.rebuild;
        self.step = at.step0 + at.pass;
        if at.pass % 2 == 1 {
            std::mem::swap(&mut self.cur, &mut self.nxt);
            std::mem::swap(&mut self.cur_aux, &mut self.nxt_aux);
            std::mem::swap(&mut self.cur_stir, &mut self.nxt_stir);
        }
        error.map_or(Ok(()), Err)
    }
}

/// Bodies per team member below which a phase (~50 ns a body) would be as short as the
/// serial hand-over between phases.
const MIN_BODIES_PER_MEMBER: usize = 64;

/// The phases of a step whose bodies are cut into chunks, each cut by its own expected cost
/// (no chunk of a phase may start before the last one of the phase before is done):
/// marking the sleepers a moving body touches (sleeping only), the forces of owned pairs
/// (phase A), the reactions and the update (phase B).
const MARK: usize = 0;
const FORCES: usize = 1;
const INTEGRATE: usize = 2;
const PHASES: usize = 3;

/// Per phase, the bounds of its chunks for a team of `size` over `list` (n bodies), the
/// members' shares of about equal expected time: a body weighs 2 and each entry of its own
/// row (phase A) or of its transposed row (phase B) 1; marking: 1 per body and per entry of
/// both rows; by count before the first build. The physics does not depend on the bounds.
fn chunk_bounds(list: &NeighbourList, n: usize, size: usize) -> [Vec<usize>; PHASES] {
    let built = list.len() == n;
    std::array::from_fn(|phase| {
        let weight = |b: usize| match (built, phase) {
            (false, _) => b as f64,
            (true, MARK) => (b + list.start[b] + list.t_start[b]) as f64,
            (true, FORCES) => (2 * b + list.start[b]) as f64,
            (true, _) => (2 * b + list.t_start[b]) as f64,
        };
        team::chunk_bounds(n, size, weight)
    })
}

/// The phase a team is in.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// Before the first pass.
    Start,
    /// A list build's rows and walls (over the force phase's old chunks).
    Rows,
    Mark,
    Forces,
    Integrate,
}

/// Where the team is: pass `pass` of `..end` (pass 0: the setup pass with a half kick,
/// forces of the initial state; pass k ≥ 1: step `step0` + k, reading buffer k mod 2), its
/// stage, and whether the list is to be rebuilt before it. Once the run is over, `pass` is
/// the last pass reached (the one that failed, if a build did).
#[derive(Debug, Clone, Copy)]
struct At {
    pass: u64,
    end: u64,
    stage: Stage,
    rebuild: bool,
    step0: u64,
}

/// What the serial work between phases writes (see [`SerialCell`]): the list and what a
/// build replaces, the chunks, where the team is.
struct Built<'a> {
    list: &'a mut NeighbourList,
    /// Tangential histories per entry.
    xi: &'a mut Vec<f64>,
    /// `xi`'s elements, written in disjoint rows by the force phase.
    xi_raw: Raw<f64>,
    /// Reactions per place in the transpose.
    react: &'a mut Vec<Reaction>,
    /// `react`'s elements, each written by the owner of its pair in the force phase.
    react_raw: Raw<Reaction>,
    /// Positions at the build (the list's input).
    pos: &'a mut Vec<[f64; 2]>,
    cells: Option<Cells>,
    /// Per phase, the bounds of its chunks.
    bounds: [Vec<usize>; PHASES],
    rebuilds: u64,
    error: Option<DemError>,
    at: At,
}

/// What the members of a team share during [`System::run`]: the read-only parts of the
/// system, and [`Raw`] views of the per-body arrays, which each chunk writes in its own
/// bodies and reads whole only in phases where nobody writes them.
struct Shared<'a> {
    cfg: &'a Config,
    props: &'a Props,
    /// The two buffers: pass k reads `bufs[k % 2]` and writes the other.
    bufs: [Buf; 2],
    load: Raw<Load>,
    partial: Raw<Partial>,
    awake: Raw<bool>,
    near_walls: Raw<u64>,
    wall_xi: Raw<f64>,
    /// One buffer of rows per chunk, for list builds.
    rows: Raw<Rows>,
    /// Per chunk of the update: the largest squared displacement of its bodies (bits).
    moved: Vec<AtomicU64>,
    /// Per chunk of the update: every body was still (asleep and not woken: its state
    /// copied unchanged).
    still: Vec<AtomicBool>,
    /// Chunks per phase.
    chunks: usize,
    built: SerialCell<Built<'a>>,
}

impl Shared<'_> {
    /// Chunk c of the open phase, on any member.
    fn chunk<const F: bool, const R: bool, const S: bool>(&self, c: usize) {
        // SAFETY: `built` is written only by `advance`, while no chunk runs.
        let b = unsafe { self.built.get() };
        let k = b.at.pass;
        let (cur, nxt) = (
            self.bufs[(k % 2) as usize],
            self.bufs[((k + 1) % 2) as usize],
        );
        let kick = if k == 0 { 0.5 } else { 1.0 };
        let range = |phase: usize| team::chunk(&b.bounds[phase], c);
        match b.at.stage {
            Stage::Start => unreachable!("no chunk before the first phase opens"),
            Stage::Rows => self.rows_of_chunk(b, c),
            Stage::Mark => self.mark_awake(range(MARK), cur),
            Stage::Forces => self.forces::<F, R, S>(range(FORCES), cur, kick),
            Stage::Integrate => {
                let (d2, still) = self.integrate::<R, S>(range(INTEGRATE), cur, nxt, kick);
                self.moved[c].store(d2.to_bits(), Ordering::Relaxed);
                self.still[c].store(still, Ordering::Relaxed);
            }
        }
    }

    /// The serial work after a phase (or before the first), and the next phase's chunk
    /// count (`None`: the run is over): after the update, the rebuild test over every
    /// chunk's displacement, and the end of the run when the last pass is done, or when
    /// every body was still in a pass (asleep, none stirring, none woken: no pair computed,
    /// each state copied into the other buffer, so each later pass would copy the same state
    /// again: a bed wholly asleep costs nothing); a list build's serial parts; a build's
    /// error ends the run too.
    fn advance<const S: bool>(&self) -> Option<usize> {
        // SAFETY: no chunk runs during an advance (`team::run`).
        let b = unsafe { self.built.get_mut() };
        let after_build = if S { Stage::Mark } else { Stage::Forces };
        b.at.stage = match b.at.stage {
            Stage::Start => return self.begin_pass::<S>(b),
            Stage::Rows => {
                self.assemble(b);
                after_build
            }
            Stage::Mark => Stage::Forces,
            Stage::Forces => Stage::Integrate,
            Stage::Integrate => {
                let half_skin2 = (0.5 * self.cfg.skin).powi(2);
                let moved = self.moved.iter().map(|m| m.load(Ordering::Relaxed));
                let max = moved.map(f64::from_bits).fold(0.0, f64::max);
                b.at.rebuild = max > half_skin2;
                let still = self.still.iter().all(|s| s.load(Ordering::Relaxed));
                if S && still && !b.at.rebuild {
                    b.at.pass = b.at.end - 1;
                }
                if b.at.pass + 1 == b.at.end {
                    return None;
                }
                b.at.pass += 1;
                return self.begin_pass::<S>(b);
            }
        };
        Some(self.chunks)
    }

    /// The start of pass `b.at.pass`: a build's serial first part (a failure ends the run)
    /// and its rows, or the pass's first phase.
    fn begin_pass<const S: bool>(&self, b: &mut Built) -> Option<usize> {
        let cur = self.bufs[(b.at.pass % 2) as usize];
        b.at.stage = match b.at.rebuild {
            true => {
                if let Err(e) = self.prepare(b, cur, b.at.step0 + b.at.pass) {
                    b.error = Some(e);
                    return None;
                }
                Stage::Rows
            }
            false if S => Stage::Mark,
            false => Stage::Forces,
        };
        Some(self.chunks)
    }

    /// Wraps x into [0, L) when periodic, takes the positions and checks them, sorts them
    /// into cells.
    fn prepare(&self, b: &mut Built, cur: Buf, step: u64) -> Result<(), DemError> {
        // SAFETY: no chunk runs during an advance.
        let cur = unsafe { cur.dy.part(0..cur.dy.len()) };
        if let Some(l) = self.cfg.period {
            for d in cur.iter_mut() {
                d.x[0] = d.x[0].rem_euclid(l);
            }
        }
        b.pos.clear();
        b.pos.extend(cur.iter().map(|d| d.x));
        check_bounds(b.pos, self.props, self.cfg.skin, step)?;
        b.cells = Some(Cells::new(&self.input(b.pos)));
        Ok(())
    }

    /// Chunk c's rows (into its own buffer) and walls within reach of its bodies, over the
    /// force phase's chunks of the old list.
    fn rows_of_chunk(&self, b: &Built, c: usize) {
        let range = team::chunk(&b.bounds[FORCES], c);
        let input = self.input(b.pos);
        let cells = b.cells.as_ref().expect("cells of the build");
        // SAFETY: each chunk writes its own buffer and its own bodies' walls.
        let rows = unsafe { self.rows.part(c..c + 1) };
        b.list
            .rows(b.xi, range.clone(), &input, cells, &mut rows[0]);
        let near = unsafe { self.near_walls.part(range.clone()) };
        for (i, out) in range.zip(near) {
            *out = self.walls_within_reach(i, b.pos[i]);
        }
    }

    /// The chunks' rows into the new list, its histories and zeroed reactions, and the
    /// chunks over the new list.
    fn assemble(&self, b: &mut Built) {
        // SAFETY: no chunk runs during an advance.
        let rows = unsafe { self.rows.all() };
        *b.list = NeighbourList::assemble(rows, &self.input(b.pos), b.xi);
        b.xi_raw = Raw::of(b.xi);
        b.react.clear();
        b.react.resize(b.list.nbr.len(), Reaction::default());
        b.react_raw = Raw::of(b.react);
        b.bounds = chunk_bounds(b.list, b.pos.len(), self.chunks / team::CHUNKS_PER_MEMBER);
        b.rebuilds += 1;
    }

    fn input<'p>(&'p self, pos: &'p [[f64; 2]]) -> BuildInput<'p> {
        BuildInput {
            pos,
            radius: &self.props.radius,
            inv_mass: &self.props.inv_mass,
            driven: &self.props.driven,
            skin: self.cfg.skin,
            history: self.cfg.law.has_friction(),
            period: self.cfg.period,
        }
    }

    /// A bit per wall closer than r + skin at the list build (a body moves less than skin / 2
    /// before the next build, so no other wall can touch it; driven bodies: none).
    fn walls_within_reach(&self, i: usize, x: [f64; 2]) -> u64 {
        let (p, skin) = (self.props, self.cfg.skin);
        if p.driven[i] {
            return 0;
        }
        self.cfg
            .walls
            .iter()
            .enumerate()
            .filter(|(_, w)| wall_distance(w, x) < p.radius[i] + skin)
            .fold(0u64, |m, (k, _)| m | 1 << k)
    }

    /// The read-only view of a phase (pass k reads `cur`).
    ///
    /// # Safety
    /// Nobody writes `cur`, `awake` or `near_walls` while it lives.
    unsafe fn pass<'p>(&'p self, b: &'p Built, cur: Buf, kick: f64) -> Pass<'p> {
        // SAFETY: per the contract.
        unsafe {
            Pass {
                cfg: self.cfg,
                p: self.props,
                cur: cur.dy.all(),
                aux: cur.aux.all(),
                list: b.list,
                awake: self.awake.all(),
                near_walls: self.near_walls.all(),
                kick,
            }
        }
    }

    /// Phase A over `range`: each listed pair once (its force on the owner written at the
    /// pair's place in the transpose), the owner's sum with its walls and weight into
    /// `partial`.
    fn forces<const F: bool, const R: bool, const S: bool>(
        &self,
        range: Range<usize>,
        cur: Buf,
        kick: f64,
    ) {
        let (nw, stride) = (self.cfg.walls.len(), self.cfg.walls.len().max(1));
        // SAFETY: in phase A each member writes the histories, reactions (at their places),
        // wall histories and partial sums of its own bodies' pairs, and nobody writes cur,
        // awake or near_walls.
        let b = unsafe { self.built.get() };
        let ctx = unsafe { self.pass(b, cur, kick) };
        let start = &b.list.start;
        let xi = unsafe { b.xi_raw.part(start[range.start]..start[range.end]) };
        let wxi = unsafe { self.wall_xi.part(range.start * stride..range.end * stride) };
        let partial = unsafe { self.partial.part(range.clone()) };
        let mut off = 0;
        for (k, (i, out)) in range.zip(partial).enumerate() {
            let len = start[i + 1] - start[i];
            let wrow = &mut wxi[k * stride..k * stride + nw];
            // SAFETY: the places of i's entries are written by i's member alone.
            *out = unsafe { ctx.own::<F, R, S>(i, &mut xi[off..off + len], b.react_raw, wrow) };
            off += len;
        }
    }

    /// Phase B over `range`: each body's reactions from the pairs it does not own (in the
    /// fixed order of the transposed list), then its update into `nxt`. Returns the largest
    /// squared displacement since the list build, and whether every body was still (asleep
    /// and not woken).
    fn integrate<const R: bool, const S: bool>(
        &self,
        range: Range<usize>,
        cur: Buf,
        nxt: Buf,
        kick: f64,
    ) -> (f64, bool) {
        // SAFETY: in phase B each member writes its own bodies' nxt and load, and nobody
        // writes cur, awake, near_walls, partial sums or reactions.
        let b = unsafe { self.built.get() };
        let ctx = unsafe { self.pass(b, cur, kick) };
        let (partial, react) = unsafe { (self.partial.all(), b.react_raw.all()) };
        let out = unsafe { nxt.dy.part(range.clone()) };
        let out_aux = unsafe { nxt.aux.part(range.clone()) };
        let out_stir = unsafe { nxt.stir.part(range.clone()) };
        let load = unsafe { self.load.part(range.clone()) };
        let (mut max, mut all_still) = (0.0f64, S);
        let outs = out.iter_mut().zip(out_aux).zip(out_stir);
        for ((i, ((out, out_aux), out_stir)), load) in range.zip(outs).zip(load) {
            let (d2, still) =
                ctx.body::<R, S>(i, (out, out_aux, out_stir), load, partial[i], react);
            max = max.max(d2);
            all_still &= still;
        }
        (max, all_still)
    }

    /// Which of `range`'s bodies take part in this step: awake ones, and sleeping ones a
    /// moving body touches.
    fn mark_awake(&self, range: Range<usize>, cur: Buf) {
        // SAFETY: in this phase each member writes its own bodies' flags; nobody writes cur.
        let l = &*unsafe { self.built.get() }.list;
        let (aux, stir, cur) = unsafe { (cur.aux.all(), cur.stir.all(), cur.dy.all()) };
        let awake = unsafe { self.awake.part(range.clone()) };
        for (i, a) in range.zip(awake) {
            *a = !aux[i].asleep || {
                let own = &l.nbr[l.start[i]..l.start[i + 1]];
                let others = &l.t_owner[l.t_start[i]..l.t_start[i + 1]];
                self.stirred(i, own, cur, stir) || self.stirred(i, others, cur, stir)
            };
        }
    }

    /// Whether one of `near` (neighbours of body i) stirs and touches i: the flag first, a
    /// byte in a small array (a plain loop: as an iterator closure it was not inlined, and a
    /// sleeping bed spent 45% of its steps here).
    #[inline(always)]
    fn stirred(&self, i: usize, near: &[u32], cur: &[Dyn], stir: &[bool]) -> bool {
        let (r, me) = (&self.props.radius, cur[i].x);
        for &j in near {
            let j = j as usize;
            if !stir[j] {
                continue;
            }
            let rs = r[i] + r[j];
            let dx = nearest(me[0] - cur[j].x[0], self.cfg.period);
            if dx * dx + (me[1] - cur[j].x[1]).powi(2) < rs * rs {
                return true;
            }
        }
        false
    }
}

/// A body's own pairs' forces (those its row lists), walls and weight, from phase A.
#[derive(Debug, Clone, Copy, Default)]
struct Partial {
    f: [f64; 2],
    pn: f64,
    torque: f64,
}

/// Every position finite, and the bounding box small enough for a cell list of O(N) cells.
fn check_bounds(pos: &[[f64; 2]], p: &Props, skin: f64, step: u64) -> Result<(), DemError> {
    let unstable = |i: usize| DemError::Unstable {
        step,
        id: p.id[i],
        pos: pos[i],
    };
    if let Some(i) = pos
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(unstable(i));
    }
    let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
    let side = 2.0 * r_max + skin;
    let limit = (64 * pos.len() + 4096) as f64;
    let extent = |a: usize| {
        let (lo, hi) = pos
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p[a]), h.max(p[a])));
        ((hi - lo) / side + 1.0, lo, hi)
    };
    let (nx, ..) = extent(0);
    let (ny, lo, hi) = extent(1);
    if nx * ny > limit {
        let mid = 0.5 * (lo + hi);
        let far = (0..pos.len())
            .max_by(|&a, &b| (pos[a][1] - mid).abs().total_cmp(&(pos[b][1] - mid).abs()))
            .unwrap_or(0);
        return Err(unstable(far));
    }
    Ok(())
}

/// The nearest-image separation along a periodic axis of period `period` (positions within
/// [−skin/2, L + skin/2), so one shift suffices).
#[inline(always)]
pub(crate) fn nearest(d: f64, period: Option<f64>) -> f64 {
    match period {
        Some(l) if d > 0.5 * l => d - l,
        Some(l) if d < -0.5 * l => d + l,
        _ => d,
    }
}

fn wall_distance(wall: &Wall, x: [f64; 2]) -> f64 {
    (x[0] - wall.origin[0]) * wall.normal[0] + (x[1] - wall.origin[1]) * wall.normal[1]
}

impl Props {
    fn new(cfg: &Config, bodies: &[Body]) -> Props {
        let mass = |b: &Body| cfg.density * std::f64::consts::PI * b.radius * b.radius;
        Props {
            id: bodies.iter().map(|b| b.id).collect(),
            kind: bodies.iter().map(|b| b.kind).collect(),
            radius: bodies.iter().map(|b| b.radius).collect(),
            inv_mass: bodies
                .iter()
                .map(|b| if b.driven { 0.0 } else { 1.0 / mass(b) })
                .collect(),
            inv_inertia: bodies
                .iter()
                .map(|b| {
                    if b.driven {
                        0.0
                    } else {
                        2.0 / (mass(b) * b.radius * b.radius)
                    }
                })
                .collect(),
            gmass: bodies
                .iter()
                .map(|b| if b.driven { 0.0 } else { mass(b) })
                .collect(),
            driven: bodies.iter().map(|b| b.driven).collect(),
        }
    }
}

/// Read-only view of the current step for the parallel passes.
struct Pass<'a> {
    cfg: &'a Config,
    p: &'a Props,
    cur: &'a [Dyn],
    aux: &'a [Aux],
    list: &'a NeighbourList,
    /// Per body, whether it takes part in the step (sleeping only).
    awake: &'a [bool],
    near_walls: &'a [u64],
    kick: f64,
}

impl Pass<'_> {
    /// Phase A for body i: the forces of the pairs its row lists (each written at the pair's
    /// place in `react` for the partner's reaction), its walls and its weight.
    ///
    /// # Safety
    /// No other member reads or writes the places of i's entries in `react` meanwhile.
    #[inline(always)]
    unsafe fn own<const F: bool, const R: bool, const S: bool>(
        &self,
        i: usize,
        xi: &mut [f64],
        react: Raw<Reaction>,
        wall_xi: &mut [f64],
    ) -> Partial {
        let (p, law, dt) = (self.p, &self.cfg.law, self.cfg.dt);
        let me = self.cur[i];
        let awake_i = !S || self.awake[i];
        let ri = p.radius[i];
        let g = self.cfg.gravity;
        let period = self.cfg.period;
        let mut part = Partial {
            f: [p.gmass[i] * g[0], p.gmass[i] * g[1]],
            pn: 0.0,
            torque: 0.0,
        };
        let row = self.list.start[i]..self.list.start[i + 1];
        let (pairs, places) = (&self.list.pair[row.clone()], &self.list.t_pos[row]);
        for ((pc, &at), xi) in pairs.iter().zip(places).zip(xi.iter_mut()) {
            let j = pc.j as usize;
            if S && !awake_i && !self.awake[j] {
                continue;
            }
            let o = &self.cur[j];
            let dx = [nearest(me.x[0] - o.x[0], period), me.x[1] - o.x[1]];
            let d2 = dx[0] * dx[0] + dx[1] * dx[1];
            if d2 >= pc.rs * pc.rs {
                *xi = 0.0;
                // SAFETY: per the contract.
                unsafe { react.set(at as usize, Reaction::default()) };
                continue;
            }
            let dist = d2.sqrt();
            let inv = 1.0 / dist;
            let kin = Kinematics {
                n: [dx[0] * inv, dx[1] * inv],
                delta: pc.rs - dist,
                dv: [me.v[0] - o.v[0], me.v[1] - o.v[1]],
                spin: if R {
                    ri * self.aux[i].w + p.radius[j] * self.aux[j].w
                } else {
                    0.0
                },
                sqrt_meff: pc.sqrt_meff,
            };
            let hist = if F { Some(xi) } else { None };
            let c = contact(law, &kin, hist, dt);
            let q = Reaction {
                f: c.f,
                normal: c.normal,
                tangential: c.tangential,
            };
            // SAFETY: per the contract.
            unsafe { react.set(at as usize, q) };
            part.f[0] += c.f[0];
            part.f[1] += c.f[1];
            part.pn += c.normal;
            if R {
                part.torque -= ri * c.tangential;
            }
        }
        let near = self.near_walls[i];
        if near != 0 && awake_i {
            self.walls::<F, R>(i, &me, near, &mut part, wall_xi);
        }
        part
    }

    /// The contacts of grain i with the walls in `near` (a bit per wall), added to its
    /// partial sums.
    #[inline(always)]
    fn walls<const F: bool, const R: bool>(
        &self,
        i: usize,
        me: &Dyn,
        mut near: u64,
        part: &mut Partial,
        wall_xi: &mut [f64],
    ) {
        let (p, law, dt) = (self.p, &self.cfg.law, self.cfg.dt);
        let ri = p.radius[i];
        while near != 0 {
            let w = near.trailing_zeros() as usize;
            near &= near - 1;
            let wall = &self.cfg.walls[w];
            let d = wall_distance(wall, me.x);
            if d >= ri {
                if F {
                    wall_xi[w] = 0.0;
                }
                continue;
            }
            let kin = Kinematics {
                n: wall.normal,
                delta: ri - d,
                dv: me.v,
                spin: if R { ri * self.aux[i].w } else { 0.0 },
                sqrt_meff: (1.0 / p.inv_mass[i]).sqrt(),
            };
            let hist = if F { Some(&mut wall_xi[w]) } else { None };
            let c = contact(law, &kin, hist, dt);
            part.f[0] += c.f[0];
            part.f[1] += c.f[1];
            part.pn += c.normal;
            if R {
                part.torque -= ri * c.tangential;
            }
        }
    }

    /// Phase B for body i: its partial sums plus the reactions of the pairs others own, then
    /// its update; returns its squared displacement since the list build, and whether it was
    /// still (asleep and not woken: its state copied unchanged).
    #[inline(always)]
    fn body<const R: bool, const S: bool>(
        &self,
        i: usize,
        (out, out_aux, out_stir): (&mut Dyn, &mut Aux, &mut bool),
        load: &mut Load,
        part: Partial,
        react: &[Reaction],
    ) -> (f64, bool) {
        let (me, aux) = (self.cur[i], self.aux[i]);
        if S && aux.asleep {
            if !self.awake[i] {
                *out = me;
                *out_aux = aux;
                *out_stir = false;
                load.v_now = [0.0; 2];
                load.w_now = 0.0;
                return (self.displacement2(i, me.x), true);
            }
            load.still = 0;
        }
        let (p, dt, kick) = (self.p, self.cfg.dt, self.kick);
        let Partial {
            mut f,
            mut pn,
            mut torque,
        } = part;
        let ri = p.radius[i];
        let l = self.list;
        for q in &react[l.t_start[i]..l.t_start[i + 1]] {
            f[0] -= q.f[0];
            f[1] -= q.f[1];
            pn += q.normal;
            if R {
                torque -= ri * q.tangential;
            }
        }
        let a = [f[0] * p.inv_mass[i], f[1] * p.inv_mass[i]];
        let mut v = [me.v[0] + kick * dt * a[0], me.v[1] + kick * dt * a[1]];
        let h = (kick - 0.5) * dt;
        load.f = f;
        load.pn = pn;
        load.v_now = [me.v[0] + h * a[0], me.v[1] + h * a[1]];
        let mut w = 0.0;
        if R {
            let alpha = torque * p.inv_inertia[i];
            w = aux.w + kick * dt * alpha;
            load.w_now = aux.w + h * alpha;
        }
        let mut asleep = false;
        if S && !p.driven[i] {
            let rule = self.cfg.sleep.as_ref().expect("sleep rule when S");
            let s2 = load.v_now[0].powi(2) + load.v_now[1].powi(2);
            load.still = if s2 < rule.speed * rule.speed {
                load.still + 1
            } else {
                0
            };
            asleep = load.still >= rule.steps;
        }
        let x = if asleep {
            v = [0.0; 2];
            w = 0.0;
            me.x
        } else {
            [me.x[0] + dt * v[0], me.x[1] + dt * v[1]]
        };
        *out = Dyn { x, v };
        if R || S {
            *out_aux = Aux { w, asleep };
        }
        if S {
            *out_stir = stirs(self.cfg.sleep.as_ref(), p.driven[i], v, asleep);
        }
        (self.displacement2(i, x), false)
    }

    fn displacement2(&self, i: usize, x: [f64; 2]) -> f64 {
        let r = self.list.reference[i];
        (x[0] - r[0]).powi(2) + (x[1] - r[1]).powi(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` grains, `per_row` a row, dropped in a box of walls x = 0, x = 0.25 per_row and
    /// y = 0, sleeping on.
    fn pile_of(n: u64, per_row: u64) -> System {
        let wall = |origin, normal| Wall { origin, normal };
        let cfg = Config {
            law: ContactLaw::new(1e5, 1e5, 0.3, 0.5),
            density: 1.0,
            gravity: [0.0, -1.0],
            period: None,
            dt: 2e-4,
            rotation: false,
            walls: vec![
                wall([0.0, 0.0], [1.0, 0.0]),
                wall([0.25 * per_row as f64, 0.0], [-1.0, 0.0]),
                wall([0.0, 0.0], [0.0, 1.0]),
            ],
            skin: 0.02,
            sleep: Some(SleepRule {
                speed: 0.01,
                steps: 200,
            }),
        };
        let bodies: Vec<Body> = (0..n)
            .map(|k| Body {
                id: k + 1,
                kind: 1,
                radius: if k % 3 == 0 { 0.1 } else { 0.08 },
                pos: [
                    0.12 + 0.22 * (k % per_row) as f64 + 0.01 * (k / per_row) as f64,
                    0.12 + 0.22 * (k / per_row) as f64,
                ],
                vel: [0.0; 2],
                driven: false,
            })
            .collect();
        System::new(cfg, &bodies).unwrap()
    }

    /// 40 grains in a box 2 wide.
    fn pile() -> System {
        pile_of(40, 8)
    }

    /// What a frame and the force log read of a system, bit for bit.
    fn state(s: &System) -> Vec<u64> {
        let mut v = vec![s.step_count()];
        for i in 0..s.len() {
            let b = [s.pos(i), s.vel(i), s.force(i), [s.pressure(i), s.omega(i)]];
            v.extend(b.iter().flatten().map(|x| x.to_bits()));
            v.push(s.asleep(i).into());
        }
        for c in s.contacts() {
            v.extend([
                c.i as u64,
                c.j as u64,
                c.force[0].to_bits(),
                c.normal.to_bits(),
            ]);
        }
        v
    }

    #[test]
    fn a_bed_wholly_asleep_skips_its_passes_as_if_stepped() {
        let (mut skipped, mut stepped) = (pile(), pile());
        skipped.run(30_000).unwrap();
        for _ in 0..30_000 {
            stepped.step().unwrap();
        }
        assert!(
            (0..skipped.len()).all(|i| skipped.asleep(i)),
            "the pile never slept"
        );
        assert_eq!(state(&skipped), state(&stepped));
    }

    /// Runs `steps` of `sys` in a pool of `threads`.
    fn run_on(sys: &mut System, threads: usize, steps: u64) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        assert_eq!(
            pool.install(|| sys.team_size()),
            threads,
            "400 grains: a team each"
        );
        pool.install(|| sys.run(steps)).unwrap();
    }

    /// Which member computes which chunk changes from phase to phase (and the team's size
    /// from call to call): the state stays the same bit for bit as on one thread.
    #[test]
    fn teams_of_any_size_changing_between_runs_step_bit_for_bit_alike() {
        let mut one = pile_of(400, 20);
        run_on(&mut one, 1, 3000);
        let mut mixed = pile_of(400, 20);
        for (threads, steps) in [(2, 1000), (1, 700), (3, 800), (2, 500)] {
            run_on(&mut mixed, threads, steps);
        }
        assert!(one.rebuilds() > 3, "{} list builds", one.rebuilds());
        assert_eq!(state(&one), state(&mixed));
    }
}
