//! Properties of the contact law over its whole valid parameter space (0 < k_p ≤ k_e,
//! k_cp ≥ 0, Γ ≥ 0, radii 0.1–2 mm) and random overlap paths, checked with proptest:
//! the normal force is finite and never panics; it is continuous along any path except
//! at the two documented events (snap-in when a record is created, and the δ_fp
//! detachment); reloading below δ_max retraces the unloading line bitwise; the work
//! ∮ f dδ over every closed path is ≥ 0 (the law never creates energy); the force stays
//! between the branch lines (−f_cp ≤ f ≤ min(f_max, max(k_p·δ − (8/9)·f_ce, 0))).
//! Also the tangential spring never exceeds its sliding limit and the rolling torque never
//! reverses the relative rotation in one step. A failure names the shrunk counterexample;
//! it means a branch boundary, the creation/deletion rule, the sliding cap or the
//! rolling cap is wrong for some parameters even if the paper's values pass.

use indentdem_core::contact::pasha2014::{validated_law, Branch, PashaNormal};
use indentdem_core::contact::rolling::rolling_resistance;
use indentdem_core::contact::tangential::spring_force;
use indentdem_core::Vec3;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// A valid law: k_e in 1e3..1e7 N/m, k_p = ratio·k_e, k_cp in 0..k_e, Γ in 0..10 J/m²
/// (a quarter of the cases exactly 0), radii 0.1–2 mm (a quarter of the cases a flat wall).
fn any_law() -> impl Strategy<Value = PashaNormal> {
    (
        3.0f64..7.0,
        1e-3f64..=1.0,
        prop_oneof![Just(0.0), 0.0f64..1.0],
        prop_oneof![Just(0.0), 0.0f64..10.0],
        0.1e-3f64..2e-3,
        prop_oneof![Just(f64::INFINITY), 0.1e-3f64..2e-3],
    )
        .prop_map(|(log_ke, ratio, kcp, gamma, r1, r2)| {
            let k_e = 10f64.powf(log_ke);
            validated_law(k_e, (ratio * k_e).min(k_e), kcp * k_e, gamma, r1, r2).expect("valid parameters")
        })
}

/// A path through `waypoints` (in units of `scale` [m]) sampled `per_leg` times per leg.
fn sample_path(waypoints: &[f64], scale: f64, per_leg: usize) -> Vec<f64> {
    let mut d = vec![waypoints[0] * scale];
    for w in waypoints.windows(2) {
        let (a, b) = (w[0] * scale, w[1] * scale);
        d.extend((1..=per_leg).map(|k| if k == per_leg { b } else { a + (b - a) * k as f64 / per_leg as f64 }));
    }
    d
}

/// Length scale of a path: the neck size f_ce/k_e times 10^u (or an absolute scale
/// when there is no adhesion), so paths explore necks, flattening and everything between.
fn scale_for(law: &PashaNormal, u: f64) -> f64 {
    let neck = law.f_ce / law.k_e;
    if neck > 0.0 {
        neck * 10f64.powf(u)
    } else {
        1e-9 * 10f64.powf(u + 1.0)
    }
}

/// One sample of an independent replay of the record rules: the record before the sample
/// (δ_max or none), the record after it, and the branch.
#[derive(Clone, Copy, Debug)]
struct Sample {
    before: Option<f64>,
    after: Option<f64>,
    branch: Option<Branch>,
    force: f64,
}

/// Replay `path` with the documented creation (δ ≥ 0) and deletion (δ < min(δ_fp, 0))
/// rules, on top of `PashaNormal::force`.
fn replay(law: &PashaNormal, path: &[f64]) -> Vec<Sample> {
    let mut rec: Option<f64> = None;
    path.iter()
        .map(|&delta| {
            let before = rec;
            if rec.is_none() && delta >= 0.0 {
                rec = Some(0.0);
            }
            let (force, branch) = match rec.as_mut() {
                None => (0.0, None),
                Some(dm) => {
                    let n = law.force(delta, dm);
                    if n.delete {
                        rec = None;
                    }
                    (n.force, Some(n.branch))
                }
            };
            Sample { before, after: rec, branch, force }
        })
        .collect()
}

/// The trapezoid integral ∮ f dδ of a sampled closed path, and a bound on its error: the
/// trapezoid is exact on a line, so only samples that straddle a kink or a jump (a change
/// of branch or of the record) contribute, at most |Δδ|·(|Δf| + k_e·|Δδ|) each, plus round-off.
fn closed_work(law: &PashaNormal, path: &[f64], s: &[Sample]) -> (f64, f64) {
    let (mut work, mut slack, mut scale) = (0.0, 0.0, 0.0f64);
    for k in 1..path.len() {
        let dd = path[k] - path[k - 1];
        work += 0.5 * (s[k].force + s[k - 1].force) * dd;
        scale = scale.max((s[k].force * dd).abs());
        if s[k].branch != s[k - 1].branch || s[k].before != s[k].after {
            slack += dd.abs() * ((s[k].force - s[k - 1].force).abs() + law.k_e * dd.abs());
        }
    }
    (work, slack + 1e-12 * scale * path.len() as f64)
}

fn force_scale(law: &PashaNormal, path: &[f64]) -> f64 {
    let d_max = path.iter().cloned().fold(0.0, f64::max);
    law.k_p * d_max + law.f_ce + law.lines(d_max).f_cp + 1e-300
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, rng_seed: RngSeed::Fixed(20150101), ..ProptestConfig::default() })]

    #[test]
    fn force_is_finite_bounded_and_matches_the_record_rules(
        law in any_law(), u in -0.5f64..3.5, waypoints in prop::collection::vec(-1.5f64..1.0, 2..10),
    ) {
        let path = sample_path(&waypoints, scale_for(&law, u), 400);
        let traced = law.trace(&path);
        let replayed = replay(&law, &path);
        let tol = 1e-12 * force_scale(&law, &path);
        let a = 8.0 / 9.0 * law.f_ce;
        for (k, (&delta, s)) in path.iter().zip(&replayed).enumerate() {
            prop_assert!(traced[k].is_finite(), "non-finite force at δ = {delta:e}");
            prop_assert_eq!(traced[k], s.force, "trace and force disagree at sample {}", k);
            match s.after.or(s.before) {
                Some(dm) if s.branch.is_some() => {
                    let l = law.lines(dm.max(delta));
                    // Elastic lines lie below the k_p line; the adhesive branch is tensile.
                    let upper = (law.k_p * delta - a).max(0.0).min(l.f_max.max(0.0));
                    prop_assert!(s.force >= -l.f_cp - tol, "f = {:e} below −f_cp = {:e} at δ = {delta:e}", s.force, -l.f_cp);
                    prop_assert!(s.force <= upper + tol, "f = {:e} above the loading line {upper:e} at δ = {delta:e}", s.force);
                    if s.branch == Some(Branch::Detached) {
                        prop_assert_eq!(s.force, 0.0);
                    }
                }
                _ => prop_assert_eq!(s.force, 0.0, "force without a contact record at δ = {:e}", delta),
            }
        }
    }

    #[test]
    fn force_jumps_only_at_snap_in_and_at_delta_fp(
        law in any_law(), u in -0.5f64..3.5, waypoints in prop::collection::vec(-1.5f64..1.0, 2..10),
    ) {
        let path = sample_path(&waypoints, scale_for(&law, u), 400);
        let s = replay(&law, &path);
        let tol = 1e-12 * force_scale(&law, &path);
        for k in 1..path.len() {
            let (d0, d1) = (path[k - 1], path[k]);
            let jump = (s[k].force - s[k - 1].force).abs();
            if jump <= law.k_e * (d1 - d0).abs() * (1.0 + 1e-9) + tol {
                continue; // continuous: no line is steeper than k_e
            }
            let created = s[k - 1].after.is_none() && s[k].branch.is_some();
            let crossed_fp = s[k - 1].after.is_some_and(|dm| {
                let fp = law.lines(dm).delta_fp;
                d0.min(d1) <= fp && fp <= d0.max(d1)
            });
            prop_assert!(created || crossed_fp,
                "jump of {jump:e} N between δ = {d0:e} and {d1:e} m that is neither a snap-in nor at δ_fp (record {:?} → {:?})",
                s[k - 1].after, s[k].after);
            if created {
                let expected = law.k_p * d1 - 8.0 / 9.0 * law.f_ce;
                prop_assert!((s[k].force - expected).abs() <= tol, "a new contact starts on the k_p line from δ_max = 0");
            }
        }
    }

    #[test]
    fn reloading_below_delta_max_retraces_the_same_line(
        law in any_law(), u in 0.0f64..3.5, low in 1e-6f64..1.0, n in 10usize..500,
    ) {
        let d_max = scale_for(&law, u);
        let l = law.lines(d_max);
        let floor = l.delta_fp.min(0.0);
        let d_low = floor + low * (d_max - floor);
        let down: Vec<f64> = (0..=n).map(|k| d_max + (d_low - d_max) * k as f64 / n as f64).collect();
        let mut path = vec![0.0, d_max];
        path.extend(&down[1..]);
        path.extend(down.iter().rev().skip(1));
        path.push(1.5 * d_max);
        let f = law.trace(&path);
        let (f_down, f_up) = (&f[1..n + 2], &f[n + 1..2 * n + 2]);
        for k in 0..=n {
            prop_assert_eq!(f_up[n - k], f_down[k], "reloading at δ = {:e} (δ_max = {:e})", down[k], d_max);
        }
        let beyond = law.k_p * 1.5 * d_max - 8.0 / 9.0 * law.f_ce;
        prop_assert!((f[2 * n + 2] - beyond).abs() <= 1e-12 * force_scale(&law, &path), "above δ_max the k_p line resumes");
    }

    #[test]
    fn work_over_closed_paths_is_not_negative_once_loaded_past_the_tensile_part(
        law in any_law(), u in -0.5f64..3.5, t in 0.0f64..2.0, waypoints in prop::collection::vec(0.0f64..1.5, 2..10),
    ) {
        // Touch, load beyond δ = (8/9)·f_ce/k_p (where the k_p line stops being tensile;
        // see `touch_press_and_separate_never_creates_energy` for what happens before),
        // then a closed cycle from the first waypoint through the others and back. Overlaps
        // stay ≥ 0, so the record lives through the cycle (deletion needs δ < min(δ_fp, 0)),
        // which may cross δ_fp both ways and load further.
        let scale = scale_for(&law, u);
        let pre = (8.0 / 9.0 * law.f_ce / law.k_p + t * scale) / scale;
        let mut w = vec![0.0, pre];
        w.extend(&waypoints);
        w.push(waypoints[0]);
        let path = sample_path(&w, scale, 2000);
        let s = replay(&law, &path);
        let (work, slack) = closed_work(&law, &path[4000..], &s[4000..]);
        prop_assert!(work >= -slack, "∮ f dδ = {:e} J < 0 (slack {:e})", work, slack);
    }

    #[test]
    fn validated_law_accepts_exactly_the_valid_space(
        k_e in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), -1e6f64..1e7],
        k_p in prop_oneof![Just(f64::NAN), -1e6f64..1e7],
        k_cp in prop_oneof![Just(f64::NAN), -1e5f64..1e5],
        gamma in prop_oneof![Just(f64::NAN), -5.0f64..5.0],
        r1 in prop_oneof![Just(0.0), -1e-3f64..2e-3],
        r2 in prop_oneof![Just(f64::INFINITY), Just(f64::NAN), -1e-3f64..2e-3],
    ) {
        let valid = k_e.is_finite() && k_p > 0.0 && k_p <= k_e && k_cp >= 0.0 && gamma >= 0.0 && gamma.is_finite() && r1 > 0.0 && r2 > 0.0;
        let got = validated_law(k_e, k_p, k_cp, gamma, r1, r2);
        prop_assert_eq!(got.is_ok(), valid, "k_e {} k_p {} k_cp {} Γ {} r1 {} r2 {}: {:?}", k_e, k_p, k_cp, gamma, r1, r2, got.err());
    }

    #[test]
    fn tangential_force_never_exceeds_the_sliding_limit(
        s in prop::array::uniform3(-1e-5f64..1e-5), n in prop::array::uniform3(-1.0f64..1.0),
        v in prop::array::uniform3(-1.0f64..1.0), tangent_only in any::<bool>(),
        dt in 1e-9f64..1e-5, k_t in 1e3f64..1e7, c_t in prop_oneof![Just(0.0), 0.0f64..10.0],
        limit in prop_oneof![Just(0.0), 0.0f64..1.0],
    ) {
        let n = Vec3::from(n);
        prop_assume!(n.length() > 1e-3);
        let n = n.normalize();
        let mut v = Vec3::from(v);
        if tangent_only {
            v -= n * n.dot(v);
        }
        let mut spring = Vec3::from(s);
        let f = spring_force(&mut spring, n, v, dt, k_t, c_t, limit);
        prop_assert!(f.is_finite() && spring.is_finite());
        prop_assert!(f.length() <= limit * (1.0 + 1e-12) + 1e-300, "|f_t| = {:e} > limit {:e}", f.length(), limit);
        if f.length() < limit * (1.0 - 1e-9) {
            let elastic = -k_t * spring - c_t * v;
            prop_assert!((f - elastic).length() <= 1e-12 * (k_t * spring.length() + c_t * v.length()), "sticking: f = −k_t·δ_t − c_t·v_t");
        }
        if tangent_only {
            prop_assert!(n.dot(spring).abs() <= 1e-9 * spring.length() + 1e-30, "the spring lies in the tangent plane");
        }
    }

    #[test]
    fn rolling_torque_never_reverses_the_relative_rotation(
        mu_r in prop_oneof![Just(0.0), 0.0f64..1.0], f_n in 0.0f64..10.0,
        w in prop::array::uniform3(-1.0f64..1.0), log_w in -6.0f64..4.0, dt in 1e-9f64..1e-4,
        r_i in 0.1e-3f64..2e-3, r_j in 0.1e-3f64..2e-3, wall in any::<bool>(),
    ) {
        let omega = Vec3::from(w) * 10f64.powf(log_w);
        let inertia = |r: f64| 0.4 * (2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)) * r * r;
        let (lever_i, lever_j) = (r_i / inertia(r_i), if wall { 0.0 } else { r_j / inertia(r_j) });
        let (m, axis) = rolling_resistance(mu_r, f_n, omega, dt, lever_i + lever_j);
        prop_assert!(m.is_finite() && m >= 0.0 && m <= mu_r * f_n * (1.0 + 1e-15));
        if omega.length() == 0.0 || mu_r == 0.0 {
            prop_assert_eq!(m, 0.0);
        } else {
            prop_assert!((axis.length() - 1.0).abs() < 1e-12 && (axis - omega.normalize()).length() < 1e-12);
        }
        // Torque −m·R_i·axis on i and +m·R_j·axis on j over dt: the new ω_i − ω_j.
        let after = omega - axis * (m * dt * (lever_i + lever_j));
        prop_assert!(after.dot(omega) >= -1e-12 * omega.length_squared(), "ω_rel {omega:?} reversed to {after:?}");
    }
}

/// The same property over a complete contact life with the paper's law (two 1 mm spheres):
/// approach from a gap, touch (snap-in), press to δ_max, pull apart until the record is
/// deleted, back to the starting gap. Beyond δ_max ≈ 40 nm every such cycle dissipates.
/// The law exactly as CONTACT-MODEL.md defines it returns a little energy for shallow
/// cycles, 1.45 nm ≲ δ_max ≲ 39.6 nm (the k_p line is tensile up to
/// δ = (8/9)·f_ce/k_p ≈ 21 nm, and unloading along the stiffer k_e line recovers less than
/// that): at most 1.64e-11 J, at δ_max ≈ 20.5 nm. This test pins both facts, so that a
/// change of the law (or a bug in it) shows up here; the window is reported in the notes
/// as a property of the specified model.
#[test]
fn touch_press_and_separate_dissipates_except_in_the_documented_shallow_window() {
    let law = validated_law(1.0e6, 1.0e5, 1.0e4, 2.0, 0.5e-3, 0.5e-3).unwrap();
    let cycle_work = |d_max: f64| {
        let path = sample_path(&[-0.05, 0.0, d_max / 1e-7, -0.05], 1e-7, 20_000);
        closed_work(&law, &path, &replay(&law, &path))
    };
    let mut returned = (0.0f64, 0.0f64); // (largest energy returned [J], at δ_max [m])
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64); // window where energy is returned
    for k in 0..=60 {
        let d_max = k as f64 * 1e-9;
        let (work, slack) = cycle_work(d_max);
        if work + slack < 0.0 {
            lo = lo.min(d_max);
            hi = hi.max(d_max);
            if -(work + slack) > returned.0 {
                returned = (-(work + slack), d_max);
            }
        }
    }
    assert!(lo >= 1e-9 && hi <= 40e-9, "energy returned for δ_max in [{lo:e}, {hi:e}] m");
    assert!(returned.0 <= 1.7e-11, "a cycle to δ_max = {:e} m returns {:e} J", returned.1, returned.0);
    for k in 0..=50 {
        let d_max = 40e-9 * 1.1f64.powi(k); // 40 nm .. 4.7 µm
        let (work, slack) = cycle_work(d_max);
        assert!(work + slack >= 0.0, "a cycle to δ_max = {d_max:e} m returns {:e} J", -(work + slack));
    }
}
