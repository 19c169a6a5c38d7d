//! The batched, branch-free particle–particle law (`contact::batch`, eight contacts per
//! call, compiled for AVX-512, AVX2 and portably) gives exactly the bits of the scalar law
//! (`kinematics::particle_pair` + `contact::evaluate_with`, the form the walls and the
//! oracle use): forces, torques, δ_max, springs, creation and deletion, on every branch of
//! the normal law, sliding or sticking, rolling capped or not. And a whole world gives the
//! same state digest with every kernel the CPU has.

mod common;

use indentdem_core::contact::batch::{evaluate_lanes, LawConsts, PairLanes};
use indentdem_core::contact::lanes::{L, M, V3, W};
use indentdem_core::contact::{evaluate_with, kinematics, ContactHistory, PairConst, PashaNormal};
use indentdem_core::generate::{seeded_rng, uniform};
use indentdem_core::materials::ContactParams;
use indentdem_core::neighbor::PairKernel;
use indentdem_core::Vec3;

/// One random pair and what the scalar law makes of it.
struct Case {
    xi: Vec3,
    xj: Vec3,
    vi: Vec3,
    vj: Vec3,
    wi: Vec3,
    wj: Vec3,
    ri: f64,
    rj: f64,
    params: ContactParams,
    konst: PairConst,
    active: bool,
    hist: ContactHistory,
}

/// The scalar pass exactly as the world ran it before the batched law: `None` when the pair
/// is untouched, else (active after, history after, force on i, torque on i, torque on j).
fn scalar(c: &Case, dt: f64) -> Option<(bool, ContactHistory, Vec3, Vec3, Vec3)> {
    let mut hist = c.hist;
    if !c.active {
        let sum = c.ri + c.rj;
        if c.xi.distance_squared(c.xj) > sum * sum {
            return None;
        }
        hist = ContactHistory::default();
    }
    let k = kinematics::particle_pair(c.xi, c.xj, c.ri, c.rj, c.vi, c.vj, c.wi, c.wj);
    let out = evaluate_with(&c.params, &k, &c.konst, dt, &mut hist);
    if !out.alive {
        return Some((false, ContactHistory::default(), Vec3::ZERO, Vec3::ZERO, Vec3::ZERO));
    }
    let t_i = k.branch_i.cross(out.tangential) - out.roll_axis * (out.roll * c.ri);
    let t_j = k.branch_j.cross(-out.tangential) + out.roll_axis * (out.roll * c.rj);
    Some((true, hist, out.force, t_i, t_j))
}

/// Whether the scalar law slid (the spring ended on the limit) and capped the rolling
/// torque, for counting that both regimes were exercised.
fn regime(c: &Case, dt: f64, after: &ContactHistory) -> (bool, bool) {
    let k = kinematics::particle_pair(c.xi, c.xj, c.ri, c.rj, c.vi, c.vj, c.wi, c.wj);
    let law = PashaNormal { k_p: c.params.k_p, k_e: c.params.k_e, k_cp: c.params.k_cp, f_ce: c.konst.f_ce };
    let mut dm = if c.active { c.hist.delta_max } else { 0.0 };
    let n = law.force(k.overlap, &mut dm);
    let limit = c.params.mu * (n.force.abs() + 2.0 * n.pull_off.abs());
    let on_limit = limit > 0.0 && (c.params.k_t * after.spring.length() - limit).abs() <= 1e-9 * limit;
    let capped = c.params.mu_r * n.force.abs() * (dt * c.konst.lever) > k.omega_rel.length();
    (on_limit, capped && k.omega_rel.length() > 0.0)
}

fn vec3(u: &mut impl FnMut() -> f64, s: f64) -> Vec3 {
    Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * (2.0 * s)
}

fn random_case(u: &mut impl FnMut() -> f64, params: ContactParams, branch_counts: &mut [usize; 6]) -> Case {
    let (ri, rj) = (0.3e-3 + 0.4e-3 * u(), 0.3e-3 + 0.4e-3 * u());
    let r_eff = ri * rj / (ri + rj);
    let (mi, mj) = (1e-6 * (0.5 + u()), 1e-6 * (0.5 + u()));
    let lever = ri / (0.4 * mi * ri * ri) + rj / (0.4 * mj * rj * rj);
    let konst = PairConst::new(&params, r_eff, mi * mj / (mi + mj), lever);
    let law = PashaNormal { k_p: params.k_p, k_e: params.k_e, k_cp: params.k_cp, f_ce: konst.f_ce };
    let active = u() < 0.8;
    let delta_max = if active && u() < 0.9 { 3e-8 * u() * u() } else { 0.0 };
    let l = law.lines(delta_max);
    // Overlaps from below detachment to beyond δ_max, so every branch occurs.
    let lo = l.delta_fp - 0.2 * l.delta_fp.abs() - 2e-10;
    let hi = delta_max + 2e-9;
    let overlap = if active { lo + (hi - lo) * u() } else { 4e-9 * (u() - 0.5) };
    let dir = vec3(u, 1.0).normalize();
    let xi = vec3(u, 1e-2);
    let xj = xi - dir * (ri + rj - overlap);
    // Springs from zero to past the sliding limit; some exactly zero, some along the normal.
    let spring = match (u() * 5.0) as u32 {
        0 => Vec3::ZERO,
        1 => dir * 1e-9,
        _ => {
            let s = 1e-8 * u();
            vec3(u, s)
        }
    };
    let w_scale = match (u() * 3.0) as u32 {
        0 => 0.0,
        1 => 0.05 * u(), // slow enough for the rolling cap
        _ => 300.0 * u(),
    };
    let case = Case {
        xi,
        xj,
        vi: {
            let s = 0.05 * u();
            vec3(u, s)
        },
        vj: {
            let s = 0.05 * u();
            vec3(u, s)
        },
        wi: vec3(u, w_scale),
        wj: if w_scale == 0.0 {
            Vec3::ZERO
        } else {
            {
                let s = w_scale * u();
                vec3(u, s)
            }
        },
        ri,
        rj,
        params,
        konst,
        active,
        hist: ContactHistory { delta_max, spring },
    };
    let branch = if !active {
        5
    } else if overlap >= delta_max {
        0
    } else if overlap >= l.delta_cp {
        1
    } else if overlap >= l.delta_fp {
        2
    } else if overlap < l.delta_fp.min(0.0) {
        4
    } else {
        3
    };
    branch_counts[branch] += 1;
    case
}

fn lanes_of(cases: &[Case]) -> PairLanes {
    let pick = |f: &dyn Fn(&Case) -> f64| L(std::array::from_fn(|l| f(&cases[l])));
    let pick3 = |f: &dyn Fn(&Case) -> Vec3| V3 {
        x: L(std::array::from_fn(|l| f(&cases[l]).x)),
        y: L(std::array::from_fn(|l| f(&cases[l]).y)),
        z: L(std::array::from_fn(|l| f(&cases[l]).z)),
    };
    let law = |c: &Case| LawConsts::new(&c.params).unwrap();
    PairLanes {
        xi: pick3(&|c| c.xi),
        xj: pick3(&|c| c.xj),
        vi: pick3(&|c| c.vi),
        vj: pick3(&|c| c.vj),
        wi: pick3(&|c| c.wi),
        wj: pick3(&|c| c.wj),
        ri: pick(&|c| c.ri),
        rj: pick(&|c| c.rj),
        k_p: pick(&|c| law(c).k_p),
        k_e: pick(&|c| law(c).k_e),
        inv_k_e: pick(&|c| law(c).inv_k_e),
        k_cp: pick(&|c| law(c).k_cp),
        k_t: pick(&|c| law(c).k_t),
        mu: pick(&|c| law(c).mu),
        mu_r: pick(&|c| law(c).mu_r),
        f_ce: pick(&|c| c.konst.f_ce),
        c_n: pick(&|c| c.konst.c_n),
        c_t: pick(&|c| c.konst.c_t),
        lever: pick(&|c| c.konst.lever),
        active: M::from_bools(std::array::from_fn(|l| cases[l].active)),
        delta_max: pick(&|c| c.hist.delta_max),
        spring: pick3(&|c| c.hist.spring),
    }
}

fn same(a: Vec3, b: Vec3) -> bool {
    // Equal as numbers (a zero may carry either sign: a sum starting at +0 cannot tell).
    a == b
}

#[test]
fn every_lane_has_the_scalar_bits_on_every_branch() {
    let mut rng = seeded_rng(2024);
    let mut u = move || uniform(&mut rng);
    let tables = common::materials();
    let params: Vec<ContactParams> = tables.all_params().to_vec();
    let dt = 1e-7;
    let mut branches = [0usize; 6];
    let (mut slid, mut capped_roll, mut untouched) = (0, 0, 0);
    for _ in 0..20_000 / W {
        let cases: Vec<Case> = (0..W)
            .map(|_| {
                let which = (u() * params.len() as f64) as usize;
                random_case(&mut u, params[which], &mut branches)
            })
            .collect();
        let r = evaluate_lanes(&lanes_of(&cases), dt);
        for (l, c) in cases.iter().enumerate() {
            let get = |v: &V3| Vec3::new(v.x.0[l], v.y.0[l], v.z.0[l]);
            match scalar(c, dt) {
                None => {
                    untouched += 1;
                    assert!(!r.touching.lane(l), "lane {l}: untouched by the scalar law, touching here");
                }
                Some((active, hist, f, t_i, t_j)) => {
                    assert!(r.touching.lane(l));
                    assert_eq!(r.active.lane(l), active);
                    assert_eq!(r.delta_max.0[l].to_bits(), hist.delta_max.to_bits(), "δ_max, lane {l}");
                    assert!(same(get(&r.spring), hist.spring), "spring {:?} vs {:?}", get(&r.spring), hist.spring);
                    assert!(same(get(&r.force_i), f), "force {:?} vs {:?}", get(&r.force_i), f);
                    assert!(same(get(&r.torque_i), t_i), "torque on i {:?} vs {:?}", get(&r.torque_i), t_i);
                    assert!(same(get(&r.torque_j), t_j), "torque on j {:?} vs {:?}", get(&r.torque_j), t_j);
                    let (was_sliding, was_capped) = regime(c, dt, &hist);
                    slid += usize::from(was_sliding);
                    capped_roll += usize::from(was_capped);
                }
            }
        }
    }
    // Every branch of the normal law occurred many times: loading, elastic, adhesive,
    // detached kept, detached deleted, no record.
    for (b, &n) in branches.iter().enumerate() {
        assert!(n > 100, "branch {b} occurred only {n} times: {branches:?}");
    }
    assert!(
        untouched > 100 && slid > 100 && capped_roll > 100,
        "untouched {untouched}, slid {slid}, capped {capped_roll}"
    );
}

#[test]
fn every_kernel_gives_the_same_world() {
    let kernels: Vec<PairKernel> = PairKernel::ALL.into_iter().filter(|k| k.available()).collect();
    let digests: Vec<String> = kernels
        .iter()
        .map(|&k| {
            let mut world = common::column(300, 3);
            world.set_pair_kernel(k).unwrap();
            world.run(300).unwrap();
            world.state_digest()
        })
        .collect();
    eprintln!("kernels {kernels:?}");
    assert!(digests.windows(2).all(|w| w[0] == w[1]), "{kernels:?}: {digests:?}");
}
