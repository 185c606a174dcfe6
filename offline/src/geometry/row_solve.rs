//! The forward half of a supernodal Cholesky solve, `G^-1 B`, for many right-hand sides kept row
//! by row (`B` is n x w, each row `stride` values apart, `stride` a multiple of [`LANES`]).
//!
//! Eq. 7 in a space turned per frame (`edit/learned_edit.rs::solve_in_space`) solves 3l + 3
//! columns with one factor every skeleton-driven frame. Kept row by row, the update of a
//! supernode's below-diagonal rows is `x_i -= sum_c L_ic x_c` over whole rows: contiguous, so each
//! row's accumulator stays in vector registers across the supernode's columns, every `x_c` load
//! serves two target rows, and the factor is read where it lies. faer's general solve takes the
//! columns through a temporary and a scatter; here the same arithmetic runs 1.6 to 2.4 times as
//! fast for the 60 columns at 8,234 vertices, and 1.7 to 2.2 times for the 51 at 5,136 (`cargo
//! run --release -p surfpack-offline --example skeleton_speed`; a simplicial factor, each
//! column a supernode of one, also works, but 2x slower). The kernels are compiled for AVX-512
//! and AVX2 and chosen at run time; [`backward_narrow`] is the backward half for three columns.

/// Row strides are a multiple of this many values: one pass over a row's accumulators.
pub const LANES: usize = 32;

/// One supernode of the factor: columns `start..start + size`, its values column-major
/// (`size + pattern.len()` rows: the diagonal block, then the rows named by `pattern`).
pub struct Supernode<'a> {
    pub start: usize,
    pub size: usize,
    pub pattern: &'a [usize],
    pub values: &'a [f64],
}

/// The instruction sets the kernel is compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    Avx512,
    Avx2,
    Portable,
}

impl Kernel {
    /// The fastest this CPU runs.
    pub fn detect() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                return Kernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Kernel::Avx2;
            }
        }
        Kernel::Portable
    }

    /// Whether code compiled for AVX2 and FMA runs on a CPU of this kernel (AVX-512F implies
    /// both), for the builder's other vector loops.
    pub fn has_avx2_fma(self) -> bool {
        matches!(self, Kernel::Avx512 | Kernel::Avx2)
    }

    /// Whether this CPU runs it.
    pub fn available(self) -> bool {
        matches!(
            (self, Kernel::detect()),
            (Kernel::Portable, _) | (_, Kernel::Avx512) | (Kernel::Avx2, Kernel::Avx2)
        )
    }
}

/// `x <- G^-1 x` for the supernodes in order, `x` row-major with `stride` values per row, with
/// `kernel`, which must be [`available`](Kernel::available) ([`Kernel::detect`] is the fastest).
pub fn forward_with<'a>(kernel: Kernel, supernodes: impl Iterator<Item = Supernode<'a>>, x: &mut [f64], stride: usize) {
    assert!(
        stride.is_multiple_of(LANES),
        "row stride {stride} is not a multiple of {LANES}"
    );
    assert!(kernel.available(), "{kernel:?} is not available on this CPU");
    for s in supernodes {
        match kernel {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has the features the function is compiled for (checked above).
            Kernel::Avx512 => unsafe { supernode_avx512(&s, x, stride) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Kernel::Avx2 => unsafe { supernode_avx2(&s, x, stride) },
            _ => supernode::<false>(&s, x, stride),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn supernode_avx512(s: &Supernode, x: &mut [f64], stride: usize) {
    supernode::<true>(s, x, stride)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn supernode_avx2(s: &Supernode, x: &mut [f64], stride: usize) {
    supernode::<true>(s, x, stride)
}

/// One supernode: forward substitution in its diagonal block, then the update of the rows below.
/// `FUSED`: multiply-adds as one instruction (where the CPU has FMA; a software `mul_add` would
/// be slow).
#[inline(always)]
fn supernode<const FUSED: bool>(s: &Supernode, x: &mut [f64], stride: usize) {
    let (start, size) = (s.start, s.size);
    let rows = size + s.pattern.len();
    let l = |r: usize, c: usize| s.values[c * rows + r];
    // The diagonal block: x_c /= L_cc, then x_r -= L_rc x_c for the block's later rows.
    let top = &mut x[start * stride..(start + size) * stride];
    for c in 0..size {
        let (done, rest) = top.split_at_mut((c + 1) * stride);
        let xc = &mut done[c * stride..];
        let d = 1.0 / l(c, c);
        xc.iter_mut().for_each(|v| *v *= d);
        for r in c + 1..size {
            let lr = l(r, c);
            let xr = &mut rest[(r - c - 1) * stride..(r - c) * stride];
            xr.iter_mut()
                .zip(xc.iter())
                .for_each(|(y, x)| *y = madd::<FUSED>(-lr, *x, *y));
        }
    }
    if s.pattern.is_empty() {
        return;
    }
    // The rows below, two at a time; L_pc of pattern row p is values[c * rows + size + p].
    let below = |p: usize, c: usize| s.values[c * rows + size + p];
    let (head, tail) = x.split_at_mut((start + size) * stride);
    let top = &head[start * stride..];
    // Every pattern row comes after the supernode's columns.
    let row = |i: usize| (i - start - size) * stride;
    let mut p = 0;
    while p + 1 < s.pattern.len() {
        let (i0, i1) = (row(s.pattern[p]), row(s.pattern[p + 1]));
        for k in (0..stride).step_by(LANES) {
            let mut a0: [f64; LANES] = tail[i0 + k..i0 + k + LANES].try_into().unwrap();
            let mut a1: [f64; LANES] = tail[i1 + k..i1 + k + LANES].try_into().unwrap();
            for c in 0..size {
                let xc: &[f64; LANES] = top[c * stride + k..c * stride + k + LANES].try_into().unwrap();
                let (m0, m1) = (below(p, c), below(p + 1, c));
                for t in 0..LANES {
                    a0[t] = madd::<FUSED>(-m0, xc[t], a0[t]);
                    a1[t] = madd::<FUSED>(-m1, xc[t], a1[t]);
                }
            }
            tail[i0 + k..i0 + k + LANES].copy_from_slice(&a0);
            tail[i1 + k..i1 + k + LANES].copy_from_slice(&a1);
        }
        p += 2;
    }
    if p < s.pattern.len() {
        let i0 = row(s.pattern[p]);
        for k in (0..stride).step_by(LANES) {
            let mut a0: [f64; LANES] = tail[i0 + k..i0 + k + LANES].try_into().unwrap();
            for c in 0..size {
                let m0 = below(p, c);
                let xc: &[f64; LANES] = top[c * stride + k..c * stride + k + LANES].try_into().unwrap();
                for t in 0..LANES {
                    a0[t] = madd::<FUSED>(-m0, xc[t], a0[t]);
                }
            }
            tail[i0 + k..i0 + k + LANES].copy_from_slice(&a0);
        }
    }
}

/// `a b + c`.
#[inline(always)]
fn madd<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `x <- G^-T x` for the supernodes given in order (walked in reverse), three right-hand sides
/// kept as one row of four per unknown (the fourth is padding): eq. 7's final backward half
/// solve. faer's general solve spends most of its time on per-supernode temporaries at three
/// columns; on rows each entry of the factor costs one short multiply-add.
pub fn backward_narrow<'a>(supernodes: impl DoubleEndedIterator<Item = Supernode<'a>>, x: &mut [[f64; 4]]) {
    let kernel = Kernel::detect();
    for s in supernodes.rev() {
        match kernel {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has the features the function is compiled for.
            Kernel::Avx512 | Kernel::Avx2 => unsafe { backward_supernode_avx2(&s, x) },
            _ => backward_supernode::<false>(&s, x),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn backward_supernode_avx2(s: &Supernode, x: &mut [[f64; 4]]) {
    backward_supernode::<true>(s, x)
}

/// One supernode of [`backward_narrow`].
#[inline(always)]
fn backward_supernode<const FUSED: bool>(s: &Supernode, x: &mut [[f64; 4]]) {
    let (start, size) = (s.start, s.size);
    let rows = size + s.pattern.len();
    let l = |r: usize, c: usize| s.values[c * rows + r];
    // x_top -= L_bot^T x[pattern]: each pattern row read once, the supernode's rows (a few
    // hundred bytes) stay in L1 as the accumulators.
    let (head, tail) = x.split_at_mut(start + size);
    let top = &mut head[start..];
    for (p, &i) in s.pattern.iter().enumerate() {
        let xi = tail[i - start - size];
        for (c, acc) in top.iter_mut().enumerate() {
            let v = l(size + p, c);
            for t in 0..4 {
                acc[t] = madd::<FUSED>(-v, xi[t], acc[t]);
            }
        }
    }
    // The diagonal block's transpose, an upper triangle: the last unknown first.
    for c in (0..size).rev() {
        let mut acc = x[start + c];
        for r in c + 1..size {
            let (v, xr) = (l(r, c), x[start + r]);
            for t in 0..4 {
                acc[t] = madd::<FUSED>(-v, xr[t], acc[t]);
            }
        }
        let d = 1.0 / l(c, c);
        x[start + c] = acc.map(|a| a * d);
    }
}
