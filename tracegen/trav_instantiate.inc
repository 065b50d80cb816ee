/*
** trav_instantiate.inc: instantiate every template traversal for one
** precision, then forget that precision's macros.
**
** A precision block (trav_ordered.c, trav_exact.c) defines TPREC (its name:
** double, float, fixed, exact) and the plane-time macros that
** trav_ordered.inc documents (T, TSCALAR, TCTX_FIELDS, TSETUP, TTEARDOWN,
** TMOVING, TINSIDE, TPLANE, TCMP, TZERO, TNEGINF, TPOSINF, TDBL), then
** includes this file, which defines for each template its function name
** (tg_trav_<template>_<TPREC>) and helper prefix, includes it, and
** #undefs everything, so the next block starts clean.
*/
#define TCAT2_(a, b) a##b
#define TCAT_(a, b) TCAT2_(a, b)

#define TNAME TCAT_(tg_trav_ordered_, TPREC)
#define TN(x) TCAT_(TCAT_(ord_, TPREC), TCAT_(_, x))
#include "trav_ordered.inc"
#undef TNAME
#undef TN

#define TNAME TCAT_(tg_trav_thesis_, TPREC)
#define TN(x) TCAT_(TCAT_(the_, TPREC), TCAT_(_, x))
#include "trav_thesis.inc"
#undef TNAME
#undef TN

#undef TCAT2_
#undef TCAT_
#undef TPREC
#undef T
#undef TSCALAR
#undef TCTX_FIELDS
#undef TSETUP
#undef TTEARDOWN
#undef TMOVING
#undef TINSIDE
#undef TPLANE
#undef TCMP
#undef TZERO
#undef TNEGINF
#undef TPOSINF
#undef TDBL
