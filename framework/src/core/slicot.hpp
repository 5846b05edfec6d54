// Internal: the SLICOT 5.0 routines flexloc calls, and how their errors become exceptions.
//
// Fortran calling convention (gfortran): lowercase name + '_', every argument by pointer,
// column-major arrays (Eigen's default), LOGICAL = 4-byte int, and one hidden `size_t` length
// per CHARACTER argument appended after the visible arguments, in declaration order.
// Argument lists follow the SLICOT 5.0 documentation (libslicot-doc). Note SB03MD's order:
// DICO, JOB, FACT, TRANA (the example program reads them as DICO, FACT, JOB, TRANA).
#pragma once

#include <complex>
#include <cstddef>
#include <string>

namespace flexloc::slicot {

using fortran_int = int;
using fortran_logical = int;
using fortran_charlen = std::size_t;

/// Throws NumericalError("slicot_bad_argument") when `routine` (or a LAPACK routine it called)
/// reported an illegal argument, either through INFO < 0 or through xerbla_. Call it right after
/// every SLICOT call, before looking at INFO > 0. Clears the xerbla_ record.
void check_arguments(const char* routine, fortran_int info);

/// Forget any xerbla_ report of this thread (call before a SLICOT routine).
void clear_argument_error();

/// The last xerbla_ report of this thread: "DGEES argument 3", or empty.
std::string last_argument_error();

}  // namespace flexloc::slicot

extern "C" {

// op(A)' X + X op(A) = scale C (DICO = 'C'), X overwrites C.
void sb03md_(const char* dico, const char* job, const char* fact, const char* trana,
             const flexloc::slicot::fortran_int* n, double* a, const flexloc::slicot::fortran_int* lda, double* u,
             const flexloc::slicot::fortran_int* ldu, double* c, const flexloc::slicot::fortran_int* ldc,
             double* scale, double* sep, double* ferr, double* wr, double* wi, flexloc::slicot::fortran_int* iwork,
             double* dwork, const flexloc::slicot::fortran_int* ldwork, flexloc::slicot::fortran_int* info,
             flexloc::slicot::fortran_charlen dico_len, flexloc::slicot::fortran_charlen job_len,
             flexloc::slicot::fortran_charlen fact_len, flexloc::slicot::fortran_charlen trana_len);

// Q + A'X + XA - XGX = 0 by the Schur vectors of the Hamiltonian; X overwrites Q.
void sb02md_(const char* dico, const char* hinv, const char* uplo, const char* scal, const char* sort,
             const flexloc::slicot::fortran_int* n, double* a, const flexloc::slicot::fortran_int* lda, double* g,
             const flexloc::slicot::fortran_int* ldg, double* q, const flexloc::slicot::fortran_int* ldq,
             double* rcond, double* wr, double* wi, double* s, const flexloc::slicot::fortran_int* lds, double* u,
             const flexloc::slicot::fortran_int* ldu, flexloc::slicot::fortran_int* iwork, double* dwork,
             const flexloc::slicot::fortran_int* ldwork, flexloc::slicot::fortran_logical* bwork,
             flexloc::slicot::fortran_int* info, flexloc::slicot::fortran_charlen dico_len,
             flexloc::slicot::fortran_charlen hinv_len, flexloc::slicot::fortran_charlen uplo_len,
             flexloc::slicot::fortran_charlen scal_len, flexloc::slicot::fortran_charlen sort_len);

// Q + A'X + XA - (L + XB) R^-1 (L + XB)' = 0 by the extended (2N+M) pencil; R is not inverted.
void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo, const char* jobl,
             const char* sort, const flexloc::slicot::fortran_int* n, const flexloc::slicot::fortran_int* m,
             const flexloc::slicot::fortran_int* p, double* a, const flexloc::slicot::fortran_int* lda, double* b,
             const flexloc::slicot::fortran_int* ldb, double* q, const flexloc::slicot::fortran_int* ldq, double* r,
             const flexloc::slicot::fortran_int* ldr, double* l, const flexloc::slicot::fortran_int* ldl,
             double* rcond, double* x, const flexloc::slicot::fortran_int* ldx, double* alfar, double* alfai,
             double* beta, double* s, const flexloc::slicot::fortran_int* lds, double* t,
             const flexloc::slicot::fortran_int* ldt, double* u, const flexloc::slicot::fortran_int* ldu,
             const double* tol, flexloc::slicot::fortran_int* iwork, double* dwork,
             const flexloc::slicot::fortran_int* ldwork, flexloc::slicot::fortran_logical* bwork,
             flexloc::slicot::fortran_int* info, flexloc::slicot::fortran_charlen dico_len,
             flexloc::slicot::fortran_charlen jobb_len, flexloc::slicot::fortran_charlen fact_len,
             flexloc::slicot::fortran_charlen uplo_len, flexloc::slicot::fortran_charlen jobl_len,
             flexloc::slicot::fortran_charlen sort_len);

// L-infinity norm of (A, E, B, C, D) (Bruinsma-Steinbuch / Boyd-Balakrishnan iteration).
void ab13dd_(const char* dico, const char* jobe, const char* equil, const char* jobd,
             const flexloc::slicot::fortran_int* n, const flexloc::slicot::fortran_int* m,
             const flexloc::slicot::fortran_int* p, double* fpeak, double* a, const flexloc::slicot::fortran_int* lda,
             double* e, const flexloc::slicot::fortran_int* lde, double* b, const flexloc::slicot::fortran_int* ldb,
             double* c, const flexloc::slicot::fortran_int* ldc, double* d, const flexloc::slicot::fortran_int* ldd,
             double* gpeak, const double* tol, flexloc::slicot::fortran_int* iwork, double* dwork,
             const flexloc::slicot::fortran_int* ldwork, std::complex<double>* cwork,
             const flexloc::slicot::fortran_int* lcwork, flexloc::slicot::fortran_int* info,
             flexloc::slicot::fortran_charlen dico_len, flexloc::slicot::fortran_charlen jobe_len,
             flexloc::slicot::fortran_charlen equil_len, flexloc::slicot::fortran_charlen jobd_len);

// H-infinity (sub)optimal controller at a given gamma (Glover-Doyle 1988 formulas); used by
// tests as an independent judge of admissibility (INFO = 6, 7, 8 when gamma is too small).
void sb10fd_(const flexloc::slicot::fortran_int* n, const flexloc::slicot::fortran_int* m,
             const flexloc::slicot::fortran_int* np, const flexloc::slicot::fortran_int* ncon,
             const flexloc::slicot::fortran_int* nmeas, const double* gamma, double* a,
             const flexloc::slicot::fortran_int* lda, double* b, const flexloc::slicot::fortran_int* ldb, double* c,
             const flexloc::slicot::fortran_int* ldc, double* d, const flexloc::slicot::fortran_int* ldd, double* ak,
             const flexloc::slicot::fortran_int* ldak, double* bk, const flexloc::slicot::fortran_int* ldbk,
             double* ck, const flexloc::slicot::fortran_int* ldck, double* dk,
             const flexloc::slicot::fortran_int* lddk, double* rcond, const double* tol,
             flexloc::slicot::fortran_int* iwork, double* dwork, const flexloc::slicot::fortran_int* ldwork,
             flexloc::slicot::fortran_logical* bwork, flexloc::slicot::fortran_int* info);

// LAPACK/SLICOT error handler; flexloc overrides it so that an illegal
// argument is recorded and turned into an exception instead of printing or stopping.
// Defined in framework/src/slicot_errors/xerbla.cpp (library flexloc_xerbla), with the functions
// of namespace flexloc::slicot above.
void xerbla_(const char* srname, const flexloc::slicot::fortran_int* info, flexloc::slicot::fortran_charlen srname_len);

}  // extern "C"
