//! The stages chained: map → patch → temperature field → film → friction.
//!
//! Each stage is a value that later stages borrow, so a caller that moves only some
//! inputs recomputes only the stages below the first one that moved:
//!
//! | stage | depends on |
//! |---|---|
//! | [`ContactPatch`] | the map |
//! | [`ThermalStage`] | patch, V, s, μ_s, β, rubber k ρ c_r, T_ice, the reading of Eq. 1 |
//! | [`friction_stage`] | thermal stage, E, ν, ∇z, l, f, d, film solver (and k_t for the brush observation) |
//!
//! The model variant (docs/model.md §10) rides on [`ModelParams::variant`]: β by
//! effusivity enters the thermal stage; the load-weighted Eq. 27 and the brush force
//! need the friction of every contact cell, which the friction stage then keeps
//! ([`CellFriction`]) and combines after its loop.

use super::brush::brush_force_parts;
use super::contact::ContactPatch;
use super::film::{FilmContext, FilmKernel, Regime, WetSite, KERNEL_CHUNK};
use super::friction::{dry_friction, total_friction, wet_cell, FilmSolver, FILM_COORDINATES};
use super::inputs::{Kinematics, ModelParams, Operation};
use super::thermal::{thermal_field, HeatSource, ThermalField};
use super::variant::{Observation, Weighting};
use super::ModelError;

/// The temperature stage of one test: what does not move while only f, d, ∇z, l,
/// E or ν do.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalStage {
    pub kinematics: Kinematics,
    pub field: ThermalField,
    /// The wet cells as the film kernel reads them, in the order of `field.wet`
    pub sites: Vec<WetSite>,
}

impl ThermalStage {
    pub fn new(
        patch: &ContactPatch,
        op: &Operation,
        params: &ModelParams,
    ) -> Result<ThermalStage, ModelError> {
        params.validate()?;
        let kinematics = op.kinematics(&params.ice)?;
        let heat = HeatSource {
            mu_s: params.mu_s,
            beta: params.heat_partition(),
            v_s: kinematics.v_s,
            v_t: kinematics.v_t,
            conductivity: params.rubber.conductivity,
            heat_capacity: params.rubber.density * params.rubber.specific_heat,
            reading: params.variant.thermal,
        };
        let field = thermal_field(patch, &heat, kinematics.dt_melt);
        let sites = WetSite::of_cells(
            field
                .wet
                .iter()
                .map(|&idx| (patch.cells[idx].pressure, patch.cells[idx].steps)),
            patch.dx,
        );
        Ok(ThermalStage {
            kinematics,
            field,
            sites,
        })
    }
}

/// The averages one evaluation reports (docs/formats.md `simulate --json`).
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Mean viscous friction over wet cells (None without wet cells)
    pub mu_visc: Option<f64>,
    /// Dry friction (None without dry cells)
    pub mu_dry: Option<f64>,
    pub mu_total: f64,
    /// A_r = A_wet / A (Eq. 28)
    pub wet_fraction: f64,
    pub contact_area_m2: f64,
    pub wet_area_m2: f64,
    /// Mean ΔT over wet cells, K
    pub dt_wet: Option<f64>,
    /// Mean ΔT over dry cells, K
    pub dt_dry: Option<f64>,
    /// Mean ΔT over all contact cells, K
    pub dt_mean: f64,
    pub load_from_map_n: f64,
    pub n_contact: usize,
    pub n_wet: usize,
    /// Wet cells by the closed form's regime at their centre: [1, 2, 3]
    pub regime_counts: [usize; 3],
    /// Largest melting index over wet cells
    pub max_i_m: Option<f64>,
    pub kinematics: Kinematics,
    /// F_brush = Σ τ̄ ΔA, N (τ̄ the mean of min(k_t |σ| ξ, μ_cell p) over each cell), under the brush observation
    /// (docs/model.md §10; None under the direct one)
    pub brush_force: Option<f64>,
}

/// Per-cell fields over the whole map grid (row-major, None off the contact patch).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CellFields {
    pub rows: usize,
    pub cols: usize,
    pub pressure: Vec<Option<f64>>,
    pub dt: Vec<Option<f64>>,
    pub wet: Vec<Option<bool>>,
    pub film_height: Vec<Option<f64>>,
    pub mu_visc: Vec<Option<f64>>,
    pub regime: Vec<Option<Regime>>,
}

/// ∂μ_total/∂ln θ of the film and friction stage at a fixed temperature stage (the
/// wet mask and ΔT do not move with these inputs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrictionGradient {
    /// Along (ln f, ln ∇z, ln l, ln E*), E* = E/(1 − ν²)
    pub film: [f64; FILM_COORDINATES],
    /// Along ln d: μ_dry ∝ 1/d (Eq. 26), so −(1 − A_r) μ_dry (Eq. 27)
    pub ln_d: f64,
    /// ∂F_brush/∂ln θ, N, under the brush observation
    pub brush: Option<BrushGradient>,
}

/// ∂F_brush/∂ln θ at a fixed temperature stage, N: only the cells at their friction
/// limit move with the friction, only the elastic ones with k_t.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BrushGradient {
    /// Along (ln f, ln ∇z, ln l, ln E*): Σ_sliding wet w p ΔA ∂μ_cell (w: the sliding part of the cell)
    pub film: [f64; FILM_COORDINATES],
    /// Along ln d: −Σ_sliding dry w μ_dry p ΔA
    pub ln_d: f64,
    /// Along ln k_t: Σ k_t |σ| ΔA ∫_elastic ξ dξ / Δx
    pub ln_k_t: f64,
}

/// The friction of every contact cell (`patch.cells` order): the viscous value of a
/// wet cell, the patch's μ_dry for a dry one (docs/model.md §10), and in a gradient
/// evaluation each wet cell's ∂μ_cell/∂(ln f, ln ∇z, ln l, ln E*) (zero for dry cells).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CellFriction {
    pub mu: Vec<f64>,
    pub grad: Vec<[f64; FILM_COORDINATES]>,
}

/// The film and friction stage on top of a thermal stage. With `fields`, the
/// per-cell values are written there as well.
pub fn friction_stage(
    patch: &ContactPatch,
    thermal: &ThermalStage,
    params: &ModelParams,
    solver: &FilmSolver,
    fields: Option<&mut CellFields>,
) -> Result<Outcome, ModelError> {
    if !params.variant.needs_cells() {
        return stage(patch, thermal, params, solver, fields, None, None);
    }
    let mut cells = CellFriction::sized(patch, false);
    let mut o = stage(
        patch,
        thermal,
        params,
        solver,
        fields,
        None,
        Some(&mut cells),
    )?;
    combine_cells(patch, thermal, params, &mut cells, &mut o, None)?;
    Ok(o)
}

/// The friction stage with the friction of every contact cell (docs/model.md §10).
pub fn friction_cells(
    patch: &ContactPatch,
    thermal: &ThermalStage,
    params: &ModelParams,
    solver: &FilmSolver,
) -> Result<(Outcome, CellFriction), ModelError> {
    let mut cells = CellFriction::sized(patch, false);
    let mut o = stage(patch, thermal, params, solver, None, None, Some(&mut cells))?;
    combine_cells(patch, thermal, params, &mut cells, &mut o, None)?;
    Ok((o, cells))
}

/// The film and friction stage with the exact derivatives of μ_total (closed-form
/// film only: the ODE film has no closed-form derivative, and None is returned).
///
/// μ_total = A_r μ_visc + (1 − A_r) μ_dry with A_r = n_wet/n (Eq. 27), so
/// ∂μ_total/∂θ = (1/n) Σ_wet ∂μ_cell/∂θ + (1 − A_r) ∂μ_dry/∂θ.
pub fn friction_stage_gradient(
    patch: &ContactPatch,
    thermal: &ThermalStage,
    params: &ModelParams,
    solver: &FilmSolver,
) -> Result<(Outcome, Option<FrictionGradient>), ModelError> {
    if *solver != FilmSolver::Approx {
        return Ok((friction_stage(patch, thermal, params, solver, None)?, None));
    }
    let mut film = [0.0; FILM_COORDINATES];
    let mut cells = params
        .variant
        .needs_cells()
        .then(|| CellFriction::sized(patch, true));
    let mut o = stage(
        patch,
        thermal,
        params,
        solver,
        None,
        Some(&mut film),
        cells.as_mut(),
    )?;
    let n = o.n_contact as f64;
    let mut g = FrictionGradient {
        film: film.map(|v| v / n),
        ln_d: -(1.0 - o.wet_fraction) * o.mu_dry.unwrap_or(0.0),
        brush: None,
    };
    if let Some(c) = cells.as_mut() {
        combine_cells(patch, thermal, params, c, &mut o, Some(&mut g))?;
    }
    Ok((o, Some(g)))
}

impl CellFriction {
    /// NaN friction (filled by the stage) and, for a gradient, zero derivatives, one
    /// per contact cell.
    fn sized(patch: &ContactPatch, with_grad: bool) -> CellFriction {
        let n = patch.cells.len();
        CellFriction {
            mu: vec![f64::NAN; n],
            grad: if with_grad {
                vec![[0.0; FILM_COORDINATES]; n]
            } else {
                Vec::new()
            },
        }
    }
}

/// After the stage's loop over wet cells: dry cells take μ_dry; the load-weighted
/// Eq. 27 replaces μ_total (and its gradient); the brush observation adds F_brush
/// (and its gradient). docs/model.md §10.
fn combine_cells(
    patch: &ContactPatch,
    thermal: &ThermalStage,
    params: &ModelParams,
    cells: &mut CellFriction,
    o: &mut Outcome,
    grad: Option<&mut FrictionGradient>,
) -> Result<(), ModelError> {
    let mut wet = vec![false; patch.cells.len()];
    for &i in &thermal.field.wet {
        wet[i] = true;
    }
    let mu_dry = o.mu_dry.unwrap_or(0.0);
    for (m, _) in cells.mu.iter_mut().zip(&wet).filter(|(_, w)| !**w) {
        *m = mu_dry;
    }
    let with_grad = !cells.grad.is_empty();
    let mut g = grad;
    if params.variant.weighting == Weighting::Load {
        // μ_total = Σ μ_cell p / Σ p over contact cells
        let (mut sum_p, mut sum_mu_p, mut sum_dry_p) = (0.0, 0.0, 0.0);
        let mut film = [0.0; FILM_COORDINATES];
        for (c, cell) in patch.cells.iter().enumerate() {
            let p = cell.pressure;
            sum_p += p;
            sum_mu_p += cells.mu[c] * p;
            if !wet[c] {
                sum_dry_p += p;
            } else if with_grad {
                for (a, b) in film.iter_mut().zip(cells.grad[c]) {
                    *a += b * p;
                }
            }
        }
        o.mu_total = sum_mu_p / sum_p;
        if let Some(g) = g.as_deref_mut() {
            g.film = film.map(|v| v / sum_p);
            g.ln_d = -mu_dry * sum_dry_p / sum_p;
        }
    }
    if params.variant.observation == Observation::Brush {
        // |σ| = |s| / (1 + s) = v_s / V_t (Eq. 30)
        let kin = thermal.kinematics;
        let sigma = kin.v_s / kin.v_t;
        let mut bg = BrushGradient::default();
        let area = patch.cell_area();
        let (force, elastic) = brush_force_parts(patch, &cells.mu, params.k_t, sigma, |c, w| {
            // w of the cell's length slides: its stress moves with μ_cell there
            let p = w * patch.cells[c].pressure;
            if !wet[c] {
                bg.ln_d -= mu_dry * p * area;
            } else if with_grad {
                for (a, b) in bg.film.iter_mut().zip(cells.grad[c]) {
                    *a += b * p * area;
                }
            }
        })?;
        bg.ln_k_t = elastic;
        o.brush_force = Some(force);
        if let Some(g) = g {
            g.brush = Some(bg);
        }
    }
    Ok(())
}

fn stage(
    patch: &ContactPatch,
    thermal: &ThermalStage,
    params: &ModelParams,
    solver: &FilmSolver,
    mut fields: Option<&mut CellFields>,
    mut grad: Option<&mut [f64; FILM_COORDINATES]>,
    mut cells: Option<&mut CellFriction>,
) -> Result<Outcome, ModelError> {
    // The inputs this stage uses are checked here too: a cached thermal stage was
    // validated with other values of them.
    params.validate()?;
    let kin = thermal.kinematics;
    let th = &thermal.field;
    let rubber = &params.rubber;
    let ctx = FilmContext::new(
        kin.v_s,
        kin.dt_melt,
        rubber.reduced_modulus(),
        params.gradz,
        params.l,
        params.f,
        &params.ice,
    );
    let mut sum_mu = 0.0;
    let mut regime_counts = [0usize; 3];
    let mut max_i_m: Option<f64> = None;
    if let Some(fl) = fields.as_deref_mut() {
        *fl = CellFields::empty(patch);
        for (idx, cell) in patch.cells.iter().enumerate() {
            let at = cell.row * patch.cols + cell.col;
            fl.pressure[at] = Some(cell.pressure);
            fl.dt[at] = Some(th.dt[idx]);
            fl.wet[at] = Some(false);
        }
    }
    match solver {
        FilmSolver::Approx if fields.is_none() && cells.is_none() => {
            // The hot path: the kernel over chunks of wet cells, no allocation.
            let kernel = FilmKernel::new(&ctx);
            let mut mu = [0.0; KERNEL_CHUNK];
            for sites in thermal.sites.chunks(KERNEL_CHUNK) {
                let mu = &mut mu[..sites.len()];
                let s = match grad.as_deref_mut() {
                    Some(g) => kernel.cells_gradient(sites, mu, g),
                    None => kernel.cells(sites, mu),
                };
                sum_mu += mu.iter().sum::<f64>();
                for (c, n) in regime_counts.iter_mut().zip(s.regime_counts) {
                    *c += n;
                }
                if let Some(m) = s.max_i_m {
                    max_i_m = Some(max_i_m.map_or(m, |x: f64| x.max(m)));
                }
            }
        }
        _ => {
            let mut note = |mu: f64, regime: Regime, i_m: f64| {
                sum_mu += mu;
                regime_counts[regime as usize - 1] += 1;
                max_i_m = Some(max_i_m.map_or(i_m, |m: f64| m.max(i_m)));
            };
            let kernel = FilmKernel::new(&ctx);
            for (&idx, site) in th.wet.iter().zip(&thermal.sites) {
                let (mu, h, regime, i_m) = match (solver, grad.as_deref_mut()) {
                    (FilmSolver::Approx, Some(g)) => {
                        let (w, dw) = kernel.cell_gradient(site);
                        for (a, b) in g.iter_mut().zip(dw) {
                            *a += b;
                        }
                        if let Some(c) = cells.as_deref_mut() {
                            c.grad[idx] = dw;
                        }
                        (w.mu, f64::NAN, w.regime, w.i_m)
                    }
                    (FilmSolver::Approx, None) => {
                        let w = kernel.cell(site);
                        let h = fields.as_ref().map_or(f64::NAN, |_| kernel.height(site));
                        (w.mu, h, w.regime, w.i_m)
                    }
                    (FilmSolver::Ode(_), _) => {
                        let w =
                            wet_cell(&ctx, site.p, site.x_a, site.x_b, solver, fields.is_some())?;
                        (w.mu, w.h, w.regime, w.i_m)
                    }
                };
                note(mu, regime, i_m);
                if let Some(c) = cells.as_deref_mut() {
                    c.mu[idx] = mu;
                }
                if let Some(fl) = fields.as_deref_mut() {
                    let cell = &patch.cells[idx];
                    let at = cell.row * patch.cols + cell.col;
                    fl.wet[at] = Some(true);
                    fl.film_height[at] = Some(h);
                    fl.mu_visc[at] = Some(mu);
                    fl.regime[at] = Some(regime);
                }
            }
        }
    }
    let n = patch.cells.len();
    let n_wet = th.wet.len();
    let wet_fraction = n_wet as f64 / n as f64;
    let mu_visc = (n_wet > 0).then(|| sum_mu / n_wet as f64);
    let mu_dry = match (th.dry_mean_dt_per_vs, th.dry_mean_p) {
        (Some(s), Some(p)) => Some(dry_friction(
            params.ice.conductivity,
            rubber.conductivity,
            s,
            params.d,
            p,
        )),
        _ => None,
    };
    Ok(Outcome {
        mu_visc,
        mu_dry,
        mu_total: total_friction(wet_fraction, mu_visc, mu_dry),
        wet_fraction,
        contact_area_m2: patch.area(),
        wet_area_m2: n_wet as f64 * patch.cell_area(),
        dt_wet: th.wet_mean_dt,
        dt_dry: th.dry_mean_dt,
        dt_mean: th.mean_dt,
        load_from_map_n: patch.load,
        n_contact: n,
        n_wet,
        regime_counts,
        max_i_m,
        kinematics: kin,
        brush_force: None,
    })
}

impl CellFields {
    fn empty(patch: &ContactPatch) -> CellFields {
        let n = patch.rows * patch.cols;
        CellFields {
            rows: patch.rows,
            cols: patch.cols,
            pressure: vec![None; n],
            dt: vec![None; n],
            wet: vec![None; n],
            film_height: vec![None; n],
            mu_visc: vec![None; n],
            regime: vec![None; n],
        }
    }
}

/// One whole forward evaluation, map patch to μ_total.
pub fn evaluate(
    patch: &ContactPatch,
    op: &Operation,
    params: &ModelParams,
    solver: &FilmSolver,
) -> Result<Outcome, ModelError> {
    let thermal = ThermalStage::new(patch, op, params)?;
    friction_stage(patch, &thermal, params, solver, None)
}

/// A forward evaluation that also returns every cell field (for maps and pictures).
pub fn evaluate_fields(
    patch: &ContactPatch,
    op: &Operation,
    params: &ModelParams,
    solver: &FilmSolver,
) -> Result<(Outcome, CellFields), ModelError> {
    let thermal = ThermalStage::new(patch, op, params)?;
    let mut fields = CellFields::default();
    let out = friction_stage(patch, &thermal, params, solver, Some(&mut fields))?;
    Ok((out, fields))
}
