/* @BANNER@ */
/* The real type of the whole library: double unless AUVPOLAR_SINGLE is defined. */
#ifndef AUVPOLAR_TYPES_H
#define AUVPOLAR_TYPES_H
#ifdef AUVPOLAR_SINGLE
/* Single precision: type-generic maths so sin() on a float calls sinf(); build the
 * library with -fsingle-precision-constant so CasADi's literals stay float too. */
#include <tgmath.h>
typedef float auvpolar_real;
#else
#include <math.h>
typedef double auvpolar_real;
#endif
#define casadi_real auvpolar_real
#define casadi_int int
#endif
