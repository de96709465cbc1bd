//! The small dense kernels of the reduced-space backend, one per file.
//!
//! The matrices are tiny (`n = k + 1` is 2 to ~10; the IPM's `W^-1 G` has
//! `2 M + 3 L` rows) and the kernels run inside the per-vertex loop, so they
//! work in place on row-major slices with caller-owned buffers (no
//! allocation) and a fixed operation order (deterministic, bit-identical on
//! every thread). Which of them beat nalgebra's in-place equivalents on
//! these sizes, and which were replaced, is measured by
//! `cargo bench -p graspsynth-sub2 --features bench --bench kernels`
//! (BENCHMARKS.md).
//!
//! - [`jacobi_svd`]: one-sided Jacobi SVD (once per grasp);
//! - [`lu`]: LU with partial pivoting and its solves (dual simplex basis,
//!   polish KKT system);
//! - [`qr`]: Householder QR and `Q^T` (IPM Newton system);
//! - [`triangular`]: forward and back substitution, with or without
//!   transposition, shared by the three factorisations.
//!
//! No file here names anything outside this directory except nalgebra
//! (their `#[cfg(test)]` modules aside, which use the crate's test
//! support), so the benches can include them as they are.

// Index loops mirror the row/column bookkeeping of the kernels.
#![allow(clippy::needless_range_loop)]

pub(crate) mod jacobi_svd;
pub(crate) mod lu;
pub(crate) mod qr;
pub(crate) mod triangular;
