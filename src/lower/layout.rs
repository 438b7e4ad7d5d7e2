//! The posture-independent structure of a model's equilibrium: which free
//! bodies get rows, which bodies each element and joint touches, where each
//! unknown's column is, and the scales.

use crate::diagnostic::Diagnostic;
use crate::eval::{eval_val, eval_vec, Env};
use crate::kinematics::poses;
use crate::model::*;
use nalgebra::Vector3;

pub(crate) const COMP: [&str; 6] = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];

#[derive(Clone, Debug)]
pub struct Layout {
    /// Bodies that get rows, in model order; each owns six rows.
    pub bodies: Vec<BodyId>,
    /// Per element: the active bodies its path touches.
    pub elem_bodies: Vec<Vec<BodyId>>,
    /// Per joint: the active bodies it acts on.
    pub joint_bodies: Vec<Vec<BodyId>>,
    /// Per joint: its index among the joints that carry a moment.
    pub moment_index: Vec<Option<usize>>,
    /// Per body of `bodies`: the elements on it and the joints acting on
    /// it (the equilibrium rows' columns, found once instead of per
    /// posture).
    pub on_body: Vec<OnBody>,
    pub n_elem: usize,
    pub n_joint: usize,
    /// Force scale in N and length scale in m.
    pub f0: f64,
    pub l0: f64,
    /// Pa per unit of a stress column: 1e6 (MPa) for loads and areas of
    /// human size, another power of ten where they are far from it.
    pub s0: f64,
    /// Activation (force / fmax) per scaled unit: 1, or a power of ten
    /// near `f0` over the median fmax where the loads are far above the
    /// muscles' strength.
    pub a0: f64,
}

/// The elements on one body and the joints acting on it, each as its
/// index and the body's place among that element's or joint's bodies.
#[derive(Clone, Debug, Default)]
pub struct OnBody {
    pub elems: Vec<(usize, usize)>,
    pub joints: Vec<(usize, usize)>,
}

impl Layout {
    pub fn body_row(&self, b: BodyId) -> Option<usize> {
        self.bodies.iter().position(|x| *x == b).map(|i| 6 * i)
    }
    pub fn n_eq(&self) -> usize {
        6 * self.bodies.len()
    }
    pub fn eq_row_name(&self, model: &Model, row: usize) -> String {
        let b = self
            .bodies
            .get(row / 6)
            .map_or("?", |b| model.bodies[*b].name.as_str());
        format!("{b}.{}", COMP.get(row % 6).unwrap_or(&"?"))
    }
    pub fn row_scale(&self, row: usize) -> f64 {
        if row % 6 < 3 {
            self.f0
        } else {
            self.f0 * self.l0
        }
    }
    /// Column of force component `k` of joint `j` (units of `f0` N).
    pub fn joint_col(&self, j: usize, k: usize) -> usize {
        self.n_elem + 3 * j + k
    }
    /// Column of moment component `k` of joint `j` (units of `f0 * l0` N*m).
    pub fn moment_col(&self, j: usize, k: usize) -> Option<usize> {
        let m = self.moment_index.get(j).copied().flatten()?;
        Some(self.n_elem + 3 * self.n_joint + 3 * m + k)
    }
    /// The columns every stage has: elements, joint forces, joint moments.
    pub fn n_base_cols(&self) -> usize {
        self.n_elem + 3 * self.n_joint + 3 * self.moment_index.iter().flatten().count()
    }
}

fn push_unique(v: &mut Vec<BodyId>, b: Option<BodyId>) {
    if let Some(b) = b {
        if !v.contains(&b) {
            v.push(b);
        }
    }
}

pub(crate) fn pow10_near(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    10f64.powf(x.log10().round())
}

pub fn gravity(model: &Model, env: &Env, diags: &mut Vec<Diagnostic>) -> Vector3<f64> {
    match &model.gravity {
        Some(g) => eval_vec(g, env, diags),
        None => Vector3::new(0.0, -9.81, 0.0),
    }
}

/// The pattern of the equilibrium rows and the scales, from the model and
/// its default posture (`env`).
pub fn layout(model: &Model, env: &Env) -> Layout {
    let mut touched: Vec<BodyId> = Vec::new();
    let elem_bodies: Vec<Vec<BodyId>> = model
        .elements
        .values()
        .map(|e| {
            let mut v = Vec::new();
            for p in &e.path {
                push_unique(&mut v, model.body_of(p.link));
            }
            // A surface's link may receive the pulls at its tangent points
            // at any posture: its rows are in the pattern at every one.
            for w in &e.wraps {
                push_unique(&mut v, model.body_of(w.link));
            }
            v.sort();
            v
        })
        .collect();
    let joint_bodies: Vec<Vec<BodyId>> = model
        .joints
        .values()
        .map(|j| {
            let mut v = Vec::new();
            if j.first != j.second {
                push_unique(&mut v, model.body_of(j.first));
                push_unique(&mut v, model.body_of(j.second));
            }
            v.sort();
            v
        })
        .collect();
    for v in elem_bodies.iter().chain(joint_bodies.iter()) {
        for b in v {
            push_unique(&mut touched, Some(*b));
        }
    }
    for l in model.loads.values() {
        push_unique(&mut touched, Some(l.body));
    }
    for link in model.links.values() {
        if link.mass.is_some() {
            push_unique(&mut touched, link.body);
        }
    }
    touched.sort();
    let mut next = 0;
    let moment_index = model
        .joints
        .values()
        .map(|j| {
            j.kind.carries_moment().then(|| {
                next += 1;
                next - 1
            })
        })
        .collect();

    // Scales from the default posture: the known loads and the model's size.
    let mut diags = Vec::new();
    let geo = poses(model, env, &mut diags);
    let load = known_load(model, env);
    let mut size = 0.0f64;
    for e in model.elements.values() {
        for p in &e.path {
            size = size.max(geo.world(p, env, &mut diags).norm());
        }
    }
    let f0 = force_scale(load);
    let areas: Vec<Option<f64>> = model
        .elements
        .values()
        .map(|e| e.pcsa.as_ref().map(|a| eval_val(a, env, &mut diags)))
        .collect();
    let s0 = stress_scale(f0, &areas);
    let fmax: Vec<Option<f64>> = model
        .elements
        .values()
        .map(|e| e.fmax.as_ref().map(|f| eval_val(f, env, &mut diags)))
        .collect();
    let a0 = ratio_scale(f0, &fmax, 1.0);
    let on = |bodies: &Vec<BodyId>, body: BodyId| bodies.iter().position(|x| *x == body);
    let on_body = touched
        .iter()
        .map(|&body| {
            let elems = (elem_bodies.iter().enumerate())
                .filter_map(|(e, bodies)| Some((e, on(bodies, body)?)))
                .collect();
            let joints = (joint_bodies.iter().enumerate())
                .filter_map(|(j, bodies)| Some((j, on(bodies, body)?)))
                .collect();
            OnBody { elems, joints }
        })
        .collect();
    Layout {
        bodies: touched,
        on_body,
        elem_bodies,
        joint_bodies,
        moment_index,
        n_elem: model.elements.len(),
        n_joint: model.joints.len(),
        f0,
        l0: if size > 0.0 { pow10_near(size) } else { 0.1 },
        s0,
        a0,
    }
}

/// The sum of the known loads' sizes at `env` (N): the weights of the
/// links with a mass and the forces of the loads.
fn known_load(model: &Model, env: &Env) -> f64 {
    let mut diags = Vec::new();
    let g = gravity(model, env, &mut diags);
    let mut load = 0.0f64;
    for link in model.links.values() {
        if let (Some((m, _)), Some(_)) = (&link.mass, link.body) {
            load += (eval_val(m, env, &mut diags) * g).norm();
        }
    }
    for l in model.loads.values() {
        if let Some(f) = &l.force {
            load += eval_vec(f, env, &mut diags).norm();
        }
    }
    load
}

/// `f0`: a power of ten near the known loads, 100 N without any.
fn force_scale(load: f64) -> f64 {
    if load > 0.0 {
        pow10_near(load)
    } else {
        100.0
    }
}

/// `s0`: Pa per unit of a stress column, a power of ten near `f0` over the
/// median area (MPa when no element has one).
fn stress_scale(f0: f64, areas: &[Option<f64>]) -> f64 {
    ratio_scale(f0, areas, 1e6)
}

/// A power of ten near `f0` over the median of `per` (at least 1), or
/// `none` when no element has a value.
fn ratio_scale(f0: f64, per: &[Option<f64>], none: f64) -> f64 {
    let mut areas: Vec<f64> = per
        .iter()
        .flatten()
        .copied()
        .filter(|a| a.is_finite() && *a > 0.0)
        .collect();
    areas.sort_by(f64::total_cmp);
    match areas.get(areas.len() / 2) {
        Some(a) => pow10_near(f0 / a).max(1.0),
        None => none,
    }
}

impl Layout {
    /// The layout with the scales of the posture `env` (`pcsa`, `fmax` its
    /// elements' values), where its known loads round to another power of
    /// ten than the layout's `f0`: a load of 1e7 N on a model whose default
    /// carries 50 N is solved in units of 1e7 N, exactly as the same model
    /// with 1e7 N in its file is. Solver tolerances are partly absolute, so
    /// a posture solved in units ten times off its loads loses accuracy
    /// (1e-5 relative in a QP objective), and at six decades Clarabel
    /// reports infeasible. `None` keeps the layout's scales. The pattern
    /// (rows, columns) is the same; only `f0`, `s0` and `a0` change.
    pub fn for_posture(
        &self,
        model: &Model,
        env: &Env,
        pcsa: &[Option<f64>],
        fmax: &[Option<f64>],
    ) -> Option<Layout> {
        let load = known_load(model, env);
        if !(load.is_finite() && load > 0.0) {
            return None;
        }
        let f0 = force_scale(load);
        if f0 == self.f0 {
            return None;
        }
        let s0 = stress_scale(f0, pcsa);
        let a0 = ratio_scale(f0, fmax, 1.0);
        Some(Layout {
            f0,
            s0,
            a0,
            ..self.clone()
        })
    }
}
