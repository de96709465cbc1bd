//! The reduction of one grasp at one pose ([`Reduced::new`]): rank-revealing
//! SVDs of `J` and `G`, the affine maps of the torques and friction rows in
//! the vertex data, the removal of directions that change nothing, and the
//! LP matrix with its dual-feasible starting basis (see the parent module
//! for the mathematics).
//!
//! Everything here runs once per grasp; the per-vertex work reads the
//! row-major maps built here.

use super::dense::jacobi_svd::{jacobi_svd_in, SvdWork};
use super::ipm::Ipm;
use super::simplex::initial_basis_in;
use super::{Fallback, Reduced, RANK_FULL, RANK_ZERO, SOC_SUPPORTED, Z_RANK};
use crate::friction::{friction_coefs, FrictionModel};
use crate::instance::Sub2Instance;
use crate::math::{DMat, DVec};

/// Gives `m` the shape `r x c`, keeping its storage (no allocation unless
/// the capacity grows); the entries are unspecified.
pub(super) fn reshape(m: &mut DMat, r: usize, c: usize) {
    if m.shape() == (r, c) {
        return;
    }
    let old = std::mem::replace(m, DMat::zeros(0, 0));
    let mut v: Vec<f64> = old.data.into();
    v.resize(r * c, 0.0);
    *m = DMat::from_vec(r, c, v);
}

/// `m = zeros(r, c)` in `m`'s storage.
fn zeros_in(m: &mut DMat, r: usize, c: usize) {
    reshape(m, r, c);
    m.fill(0.0);
}

/// `v = vec![x; len]` in `v`'s storage.
fn fill_vec<T: Clone>(v: &mut Vec<T>, len: usize, x: T) {
    v.clear();
    v.resize(len, x);
}

/// `out = a * b` (nalgebra's product, the same operations as `a * b`).
fn mul_in(a: &DMat, b: &DMat, out: &mut DMat) {
    reshape(out, a.nrows(), b.ncols());
    a.mul_to(b, out);
}

/// `out = a^T`.
fn transpose_in(a: &DMat, out: &mut DMat) {
    reshape(out, a.ncols(), a.nrows());
    a.transpose_to(out);
}

/// The entries of `m`, row by row, into `v`.
fn to_rowmajor_in(m: &DMat, v: &mut Vec<f64>) {
    v.clear();
    v.reserve(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
}

/// Entrywise absolute value of `m` into `out`.
fn abs_in(m: &DMat, out: &mut DMat) {
    reshape(out, m.nrows(), m.ncols());
    for (o, x) in out.iter_mut().zip(m.iter()) {
        *o = x.abs();
    }
}

/// Range basis, pseudo-inverse pieces and null space of a matrix (`r x c`).
#[derive(Clone, Debug)]
struct Factor {
    /// Orthonormal basis of the range (r x rank).
    range: DMat,
    /// Pseudo-inverse (c x r).
    pinv: DMat,
    /// Orthonormal basis of the null space (c x (c - rank)).
    null: DMat,
}

impl Default for Factor {
    fn default() -> Self {
        Factor {
            range: DMat::zeros(0, 0),
            pinv: DMat::zeros(0, 0),
            null: DMat::zeros(0, 0),
        }
    }
}

/// Work buffers of [`Reduced::rebuild`], kept across grasps so that the
/// reduction of a grasp whose shapes were seen before allocates only in the
/// SVDs (the entries are overwritten; nothing is carried over).
#[derive(Clone, Debug)]
pub struct ReducedScratch {
    coef: Vec<f64>,
    cmat: DMat,
    fj: Factor,
    fg: Factor,
    work: FactorWork,
    keep: Vec<usize>,
    gt: DMat,
    jt: DMat,
    prod: DMat,
    tau_r: DMat,
    tau_w: DMat,
    abs_a: DMat,
    abs_b: DMat,
    abs_c: DMat,
    abs_d: DMat,
    rt: DMat,
    p: DMat,
    t0: DMat,
    s0: DMat,
    kmat: DMat,
    dcol: DVec,
    basis_z: DMat,
    s_mat: DMat,
    q: Vec<f64>,
    w: Vec<f64>,
    gcache: FactorCache,
}

impl Default for ReducedScratch {
    fn default() -> Self {
        let z = || DMat::zeros(0, 0);
        ReducedScratch {
            coef: Vec::new(),
            cmat: z(),
            fj: Factor::default(),
            fg: Factor::default(),
            work: FactorWork::default(),
            keep: Vec::new(),
            gt: z(),
            jt: z(),
            prod: z(),
            tau_r: z(),
            tau_w: z(),
            abs_a: z(),
            abs_b: z(),
            abs_c: z(),
            abs_d: z(),
            rt: z(),
            p: z(),
            t0: z(),
            s0: z(),
            kmat: z(),
            dcol: DVec::zeros(0),
            basis_z: z(),
            s_mat: z(),
            q: Vec::new(),
            w: Vec::new(),
            gcache: FactorCache::default(),
        }
    }
}

impl ReducedScratch {
    /// Grasp-matrix factors answered from the cache so far.
    #[cfg(test)]
    pub(super) fn factor_cache_hits(&self) -> u64 {
        self.gcache.hits
    }
}

/// Most grasp matrices a [`FactorCache`] keeps (then it starts again empty);
/// about 1 KiB each for three contacts.
pub const FACTOR_CACHE_CAP: usize = 8192;

/// The factors of grasp matrices `G` seen before, keyed by the exact bits
/// of `G` (and its shape). [`factor`] is a pure function of its matrix, so
/// a kept factor is bit for bit what the SVD would give again. Candidates
/// that touch the object at the same points share `G` at each object pose
/// (it depends on the contact points and the object pose only): on
/// allegro_mug_240 the 110,000 reductions of a search have 1,604 distinct
/// `G`. Bounded by [`FACTOR_CACHE_CAP`].
#[derive(Clone, Debug, Default)]
struct FactorCache {
    /// Hash of the bits -> the entries with that hash.
    map: std::collections::HashMap<u64, Vec<FactorEntry>>,
    len: usize,
    /// Lookups answered from the cache (for the tests).
    hits: u64,
}

/// A [`FactorCache`] entry: `G`'s bits (shape first, [`key_bits`]) and its
/// factor (`None`: ill-conditioned).
type FactorEntry = (Vec<u64>, Option<Factor>);

/// The bits of `a`'s shape and entries, as a [`FactorCache`] key.
fn key_bits(a: &DMat) -> impl Iterator<Item = u64> + '_ {
    [a.nrows() as u64, a.ncols() as u64]
        .into_iter()
        .chain(a.iter().map(|x| x.to_bits()))
}

impl FactorCache {
    /// A hash of `a`'s key bits (no allocation).
    fn hash(a: &DMat) -> u64 {
        key_bits(a).fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h.rotate_left(5) ^ b).wrapping_mul(0x0100_0000_01b3)
        })
    }

    /// [`factor`] of `a` into `f`, from the cache when `a` was seen (the
    /// same bits), else computed and kept.
    fn factor(&mut self, a: &DMat, f: &mut Factor, work: &mut FactorWork) -> bool {
        let h = Self::hash(a);
        if let Some(entries) = self.map.get(&h) {
            if let Some((_, kept)) = entries
                .iter()
                .find(|(k, _)| k.iter().copied().eq(key_bits(a)))
            {
                self.hits += 1;
                return match kept {
                    Some(k) => {
                        copy_factor(k, f);
                        true
                    }
                    None => false,
                };
            }
        }
        let ok = factor(a, f, work);
        if self.len >= FACTOR_CACHE_CAP {
            self.map.clear();
            self.len = 0;
        }
        self.map
            .entry(h)
            .or_default()
            .push((key_bits(a).collect(), ok.then(|| f.clone())));
        self.len += 1;
        ok
    }
}

/// `f = k` in `f`'s storage.
fn copy_factor(k: &Factor, f: &mut Factor) {
    for (src, dst) in [
        (&k.range, &mut f.range),
        (&k.pinv, &mut f.pinv),
        (&k.null, &mut f.null),
    ] {
        reshape(dst, src.nrows(), src.ncols());
        dst.copy_from(src);
    }
}

/// The work storage of [`factor`]: the SVD's, and the indices of the
/// regular and the zero singular values.
#[derive(Clone, Debug, Default)]
struct FactorWork {
    svd: SvdWork,
    regular: Vec<usize>,
    zero: Vec<usize>,
}

/// Rank-revealing SVD with the `RANK_ZERO` / `RANK_FULL` classification,
/// into `f` (`work`: its storage); `false` if ill-conditioned.
fn factor(a: &DMat, f: &mut Factor, work: &mut FactorWork) -> bool {
    let (r, c) = a.shape();
    let FactorWork { svd, regular, zero } = work;
    jacobi_svd_in(a, svd);
    let (sv, w, v) = (&svd.sv, &svd.w, &svd.v);
    let smax = sv.iter().fold(0.0f64, |m, &x| m.max(x));
    regular.clear();
    zero.clear();
    for (i, &x) in sv.iter().enumerate() {
        if smax > 0.0 && x >= RANK_FULL * smax {
            regular.push(i);
        } else if x <= RANK_ZERO * smax || smax == 0.0 {
            zero.push(i);
        } else {
            return false;
        }
    }
    let (range, pinv, null) = (&mut f.range, &mut f.pinv, &mut f.null);
    zeros_in(range, r, regular.len());
    zeros_in(pinv, c, r);
    pinv_terms(r, c, regular, sv, w, v, range, pinv);
    zeros_in(null, c, zero.len());
    for (q, &i) in zero.iter().enumerate() {
        null.column_mut(q).copy_from(&v.column(i));
    }
    true
}

/// `range` (`r x regular.len()`, column `q` = `W`'s column `regular[q]`
/// over its singular value) and `pinv += sum_q (V_i / sigma_i) range_q^T`
/// (`c x r`, zero on entry), over the columns of column-major storage:
/// each entry of `pinv` adds its terms `(v_(col, i) * inv) * range_(row,
/// q)` in increasing `q`, the operations of the entry-by-entry loops
/// (kept in the tests), bit for bit.
#[allow(clippy::too_many_arguments)]
fn pinv_terms(
    r: usize,
    c: usize,
    regular: &[usize],
    sv: &[f64],
    w: &DMat,
    v: &DMat,
    range: &mut DMat,
    pinv: &mut DMat,
) {
    let (w, v) = (w.as_slice(), v.as_slice());
    let (range, pinv) = (range.as_mut_slice(), pinv.as_mut_slice());
    for (q, &i) in regular.iter().enumerate() {
        let inv = 1.0 / sv[i];
        let rq = &mut range[q * r..(q + 1) * r];
        for (x, &wi) in rq.iter_mut().zip(&w[i * r..(i + 1) * r]) {
            *x = wi * inv;
        }
        let vi = &v[i * c..(i + 1) * c];
        for (pcol, &rr) in pinv.chunks_exact_mut(c).zip(rq.iter()) {
            for (p, &vc) in pcol.iter_mut().zip(vi) {
                *p += vc * inv * rr;
            }
        }
    }
}

/// `p = I - range range^T` (`n x n`), `rt` holding `range^T`.
fn projector_in(range: &DMat, n: usize, rt: &mut DMat, prod: &mut DMat, p: &mut DMat) {
    transpose_in(range, rt);
    mul_in(range, rt, prod);
    reshape(p, n, n);
    p.fill_with_identity();
    *p -= &*prod;
}

impl Reduced {
    /// Reduces a (validated) instance. `Err` means clarabel must be used for
    /// this grasp.
    pub fn new(inst: &Sub2Instance) -> Result<Self, Fallback> {
        let mut red = Reduced::empty();
        red.rebuild(inst, &mut ReducedScratch::default())?;
        Ok(red)
    }

    /// A reduction of nothing (storage for [`Reduced::rebuild`]).
    pub fn empty() -> Self {
        let z = || DMat::zeros(0, 0);
        Reduced {
            m: 0,
            ld: 0,
            dd: 0,
            nr: 0,
            k: 0,
            n: 0,
            rows: 0,
            tau_r: Vec::new(),
            tau_w: Vec::new(),
            tau_r_abs: Vec::new(),
            tau_w_abs: Vec::new(),
            s_r: Vec::new(),
            s_w: Vec::new(),
            s_r_abs: Vec::new(),
            s_w_abs: Vec::new(),
            has_kin_res: false,
            kin_res: Vec::new(),
            kin_gt_abs: Vec::new(),
            has_wr_res: false,
            wr_res: Vec::new(),
            m_b: Vec::new(),
            a: Vec::new(),
            basis0: Vec::new(),
            soc: false,
            ipm: None,
            q_r: z(),
            f_r: z(),
            f_w: z(),
            zq: z(),
            zf: z(),
            t_mat: z(),
            b: Vec::new(),
            mag: Vec::new(),
            tau_p: Vec::new(),
            tau_mag: Vec::new(),
            wtot: Vec::new(),
            wmag: Vec::new(),
            res: Vec::new(),
            resmag: Vec::new(),
            u: Vec::new(),
            y: Vec::new(),
            lam: Vec::new(),
            lu: Vec::new(),
            piv: Vec::new(),
            tmp: Vec::new(),
            basis: Vec::new(),
            in_basis: Vec::new(),
            last_iterations: 0,
        }
    }

    /// [`Reduced::new`] in place: the same operations in the same order on
    /// the same inputs, into this reduction's storage and `s`'s work buffers
    /// (which grow on a new shape and are otherwise reused). After an `Err`
    /// the reduction is unusable until the next successful rebuild.
    pub fn rebuild(&mut self, inst: &Sub2Instance, s: &mut ReducedScratch) -> Result<(), Fallback> {
        let (m, l, d, dd) = (
            inst.n_joints(),
            inst.n_contacts(),
            inst.contact_dim(),
            inst.wrench_dim(),
        );
        let ld = l * d;
        let friction = FrictionModel::of_instance(inst);
        let (fr, soc) = (friction.rows_per_contact(), friction.is_soc());
        if soc && !SOC_SUPPORTED {
            return Err(Fallback::SecondOrderCone);
        }
        let nr = l * fr;
        fill_vec(&mut s.coef, nr * d, 0.0);
        friction_coefs(inst, &mut s.coef);
        // C: nr x ld, block diagonal by contact.
        let cmat = &mut s.cmat;
        zeros_in(cmat, nr, ld);
        for c in 0..l {
            for q in 0..fr {
                for a in 0..d {
                    cmat[(c * fr + q, c * d + a)] = s.coef[(c * fr + q) * d + a];
                }
            }
        }
        if !factor(&inst.j, &mut s.fj, &mut s.work) {
            return Err(Fallback::IllConditionedJ);
        }
        if !s.gcache.factor(&inst.g, &mut s.fg, &mut s.work) {
            return Err(Fallback::IllConditionedG);
        }
        let (fj, fg) = (&s.fj, &s.fg);
        transpose_in(&inst.g, &mut s.gt);
        transpose_in(&inst.j, &mut s.jt);
        let (gt, jt) = (&s.gt, &s.jt);
        mul_in(&fj.pinv, gt, &mut self.q_r); // M x D
        reshape(&mut self.f_w, fg.pinv.nrows(), fg.pinv.ncols()); // Ld x D
        self.f_w.copy_from(&fg.pinv);
        mul_in(&fg.pinv, &inst.m_b, &mut self.f_r); // Ld x D
        let (q_r, f_r, f_w) = (&self.q_r, &self.f_r, &self.f_w);
        // tau_r = M_r q_r + J^T f_r, tau_w = J^T f_w.
        mul_in(&inst.m_r, q_r, &mut s.tau_r);
        mul_in(jt, f_r, &mut s.prod);
        s.tau_r += &s.prod;
        to_rowmajor_in(&s.tau_r, &mut self.tau_r);
        mul_in(jt, f_w, &mut s.tau_w);
        to_rowmajor_in(&s.tau_w, &mut self.tau_w);
        // tau_r_abs = |M_r| |q_r| + |J^T| |f_r|, tau_w_abs = |J^T| |f_w|.
        abs_in(&inst.m_r, &mut s.abs_a);
        abs_in(q_r, &mut s.abs_b);
        mul_in(&s.abs_a, &s.abs_b, &mut s.tau_r);
        abs_in(jt, &mut s.abs_a);
        abs_in(f_r, &mut s.abs_b);
        mul_in(&s.abs_a, &s.abs_b, &mut s.prod);
        s.tau_r += &s.prod;
        to_rowmajor_in(&s.tau_r, &mut self.tau_r_abs);
        abs_in(f_w, &mut s.abs_c);
        mul_in(&s.abs_a, &s.abs_c, &mut s.tau_w);
        to_rowmajor_in(&s.tau_w, &mut self.tau_w_abs);
        // s_r = C f_r, s_w = C f_w and their scales (|f_r| in abs_b, |f_w|
        // in abs_c).
        mul_in(&s.cmat, f_r, &mut s.prod);
        to_rowmajor_in(&s.prod, &mut self.s_r);
        mul_in(&s.cmat, f_w, &mut s.prod);
        to_rowmajor_in(&s.prod, &mut self.s_w);
        abs_in(&s.cmat, &mut s.abs_d);
        mul_in(&s.abs_d, &s.abs_b, &mut s.prod);
        to_rowmajor_in(&s.prod, &mut self.s_r_abs);
        mul_in(&s.abs_d, &s.abs_c, &mut s.prod);
        to_rowmajor_in(&s.prod, &mut self.s_w_abs);
        self.has_kin_res = fj.range.ncols() < ld;
        if self.has_kin_res {
            projector_in(&fj.range, ld, &mut s.rt, &mut s.prod, &mut s.p);
            mul_in(&s.p, gt, &mut s.prod);
            to_rowmajor_in(&s.prod, &mut self.kin_res);
            abs_in(gt, &mut s.abs_a);
            to_rowmajor_in(&s.abs_a, &mut self.kin_gt_abs);
        }
        self.has_wr_res = fg.range.ncols() < dd;
        if self.has_wr_res {
            projector_in(&fg.range, dd, &mut s.rt, &mut s.prod, &mut s.p);
            to_rowmajor_in(&s.p, &mut self.wr_res);
        }
        // z = (z_q, z_f); T0 = [M_r N_q, J^T N_f], S0 = [0, C N_f].
        let (kq, kf) = (fj.null.ncols(), fg.null.ncols());
        let k0 = kq + kf;
        zeros_in(&mut s.t0, m, k0);
        zeros_in(&mut s.s0, nr, k0);
        if kq > 0 {
            mul_in(&inst.m_r, &fj.null, &mut s.prod);
            s.t0.view_mut((0, 0), (m, kq)).copy_from(&s.prod);
        }
        if kf > 0 {
            mul_in(jt, &fg.null, &mut s.prod);
            s.t0.view_mut((0, kq), (m, kf)).copy_from(&s.prod);
            mul_in(&s.cmat, &fg.null, &mut s.prod);
            s.s0.view_mut((0, kq), (nr, kf)).copy_from(&s.prod);
        }
        // Remove directions that change nothing (column-normalised SVD).
        let kmat = &mut s.kmat;
        zeros_in(kmat, m + nr, k0);
        kmat.view_mut((0, 0), (m, k0)).copy_from(&s.t0);
        kmat.view_mut((m, 0), (nr, k0)).copy_from(&s.s0);
        if s.dcol.len() != k0 {
            s.dcol = DVec::zeros(k0);
        }
        let dcol = &mut s.dcol;
        dcol.fill(0.0);
        for j in 0..k0 {
            let nrm = kmat.column(j).norm();
            dcol[j] = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
            let mut col = kmat.column_mut(j);
            col *= dcol[j];
        }
        zeros_in(&mut s.basis_z, k0, 0);
        if k0 > 0 {
            jacobi_svd_in(kmat, &mut s.work.svd);
            let (sv, vz) = (&s.work.svd.sv, &s.work.svd.v);
            let smax = sv.iter().fold(0.0f64, |m, &x| m.max(x));
            s.keep.clear();
            s.keep
                .extend((0..k0).filter(|&i| smax > 0.0 && sv[i] > Z_RANK * smax));
            zeros_in(&mut s.basis_z, k0, s.keep.len());
            for (q, &i) in s.keep.iter().enumerate() {
                for j in 0..k0 {
                    s.basis_z[(j, q)] = dcol[j] * vz[(j, i)];
                }
            }
        }
        let basis_z = &s.basis_z;
        let k = basis_z.ncols();
        let n = k + 1;
        mul_in(&s.t0, basis_z, &mut self.t_mat); // M x k
        mul_in(&s.s0, basis_z, &mut s.s_mat); // nr x k
        reshape(&mut self.zq, fj.null.nrows(), k);
        fj.null.mul_to(&basis_z.rows(0, kq), &mut self.zq);
        reshape(&mut self.zf, fg.null.nrows(), k);
        fg.null.mul_to(&basis_z.rows(kq, kf), &mut self.zf);
        let (t_mat, s_mat) = (&self.t_mat, &s.s_mat);
        let rows = 2 * m + nr;
        let a = &mut self.a;
        fill_vec(a, rows * n, 0.0);
        for i in 0..m {
            for j in 0..k {
                a[i * n + j] = t_mat[(i, j)];
                a[(m + i) * n + j] = -t_mat[(i, j)];
            }
            a[i * n + k] = -1.0;
            a[(m + i) * n + k] = -1.0;
        }
        for r in 0..nr {
            for j in 0..k {
                a[(2 * m + r) * n + j] = -s_mat[(r, j)];
            }
        }
        self.soc = soc;
        if soc {
            self.basis0.clear();
            // The interior-point method caches a function of the grasp's
            // matrix (the certificates' range basis): reset for this grasp.
            match &mut self.ipm {
                Some(ipm) => ipm.reset_grasp(2 * m, l, n),
                None => self.ipm = Some(Ipm::new(2 * m, l, n)),
            }
        } else if !initial_basis_in(a, rows, n, m, &mut self.basis0, &mut s.q, &mut s.w) {
            return Err(Fallback::NoBasis);
        }
        to_rowmajor_in(&inst.m_b, &mut self.m_b);
        (self.m, self.ld, self.dd, self.nr) = (m, ld, dd, nr);
        (self.k, self.n, self.rows) = (k, n, rows);
        fill_vec(&mut self.b, rows, 0.0);
        fill_vec(&mut self.mag, rows, 0.0);
        fill_vec(&mut self.tau_p, m, 0.0);
        fill_vec(&mut self.tau_mag, m, 0.0);
        fill_vec(&mut self.wtot, dd, 0.0);
        fill_vec(&mut self.wmag, dd, 0.0);
        fill_vec(&mut self.res, ld.max(dd), 0.0);
        fill_vec(&mut self.resmag, ld.max(dd), 0.0);
        fill_vec(&mut self.u, n, 0.0);
        fill_vec(&mut self.y, n, 0.0);
        fill_vec(&mut self.lam, n, 0.0);
        fill_vec(&mut self.lu, n * n, 0.0);
        fill_vec(&mut self.piv, n, 0);
        fill_vec(&mut self.tmp, n, 0.0);
        self.basis.clear();
        self.basis.reserve(n);
        fill_vec(&mut self.in_basis, rows, false);
        self.last_iterations = 0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instance::ConeKind;
    use crate::synth::{random_planar_grasp, random_spatial_instance, SplitMix64};

    /// [`factor`] of `a` in fresh storage: whether it accepted, and `f`.
    fn factor_of(a: &DMat, f: &mut Factor) -> bool {
        factor(a, f, &mut FactorWork::default())
    }

    #[test]
    fn pinv_terms_are_the_entry_loops_bit_for_bit() {
        // The loops pinv_terms replaced (nalgebra indexing, col-row order),
        // on the shapes of J and G and random wide / tall ones, with signed
        // zeros in W and V and rank-deficient column subsets.
        let mut rng = SplitMix64::new(61);
        for (r, c) in [(9, 12), (6, 9), (3, 4), (12, 9), (2, 2), (1, 5)] {
            for t in 0..200 {
                let val = |rng: &mut SplitMix64, i: usize| match (i + t) % 13 {
                    0 => -0.0,
                    1 => 0.0,
                    _ => rng.range(-1.0, 1.0),
                };
                let w = DMat::from_fn(r, c, |i, j| val(&mut rng, i * c + j));
                let v = DMat::from_fn(c, c, |i, j| val(&mut rng, i * c + j + 3));
                let sv: Vec<f64> = (0..c).map(|_| rng.range(0.1, 3.0)).collect();
                let regular: Vec<usize> = (0..c).filter(|&i| (i + t) % 4 != 0).collect();
                let (mut range0, mut pinv0) = (DMat::zeros(r, regular.len()), DMat::zeros(c, r));
                for (q, &i) in regular.iter().enumerate() {
                    let inv = 1.0 / sv[i];
                    for row in 0..r {
                        range0[(row, q)] = w[(row, i)] * inv;
                    }
                    for col in 0..c {
                        for row in 0..r {
                            pinv0[(col, row)] += v[(col, i)] * inv * range0[(row, q)];
                        }
                    }
                }
                let (mut range1, mut pinv1) = (DMat::zeros(r, regular.len()), DMat::zeros(c, r));
                pinv_terms(r, c, &regular, &sv, &w, &v, &mut range1, &mut pinv1);
                let bits = |m: &DMat| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&range0), bits(&range1), "{r}x{c} case {t}");
                assert_eq!(bits(&pinv0), bits(&pinv1), "{r}x{c} case {t}");
            }
        }
    }

    #[test]
    fn jacobi_factor_is_accurate() {
        let mut rng = SplitMix64::new(5);
        for i in 0..50 {
            let a = if i % 2 == 0 {
                random_planar_grasp(&mut rng, 1 + i % 3 / 2).instance().g
            } else {
                random_spatial_instance(&mut rng, ConeKind::Exact).0.g
            };
            let mut f = Factor::default();
            assert!(factor_of(&a, &mut f));
            let r = a.nrows();
            assert!((&a * &f.pinv - DMat::identity(r, r)).amax() < 1e-13);
            assert!((&a * &f.null).amax() < 1e-14);
            assert_eq!(f.range.ncols() + f.null.ncols(), a.ncols());
            let v = f.null.transpose() * &f.null;
            assert!((v - DMat::identity(f.null.ncols(), f.null.ncols())).amax() < 1e-13);
        }
        // Exactly singular: a stretched finger's Jacobian.
        let j = DMat::from_row_slice(2, 2, &[-0.1, -0.05, 0.0, 0.0]);
        let mut f = Factor::default();
        assert!(factor_of(&j, &mut f));
        assert_eq!((f.range.ncols(), f.null.ncols()), (1, 1));
        // Ill-conditioned: refused.
        let j = DMat::from_row_slice(2, 2, &[-0.1, -0.05, 0.0, 1e-9]);
        assert!(!factor_of(&j, &mut f));
    }
}
