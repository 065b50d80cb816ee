/*
** sw_internal.h: what the files of sweeps/ share and callers do not see.
**
**   sw_fail()          fill an sw_diag (printf-style, one line: fmt_vline)
**                      and return the status;
**   sw_point_config()  the cachesim config a design point stands for
**                      (plan.c).
*/
#ifndef OCTRACE_SW_INTERNAL_H
#define OCTRACE_SW_INTERNAL_H

#include "cs.h"
#include "sw.h"

sw_status sw_fail(sw_diag *diag, sw_status st, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Build the cachesim config of a point with cache factor levels v[] (as in
** sw_point.level) of spec s, named name.  The steps are in plan.c. */
sw_status sw_point_config(const sw_spec *s, const char *const *v, const char *name,
                          cs_config *out, sw_diag *diag);

#endif /* OCTRACE_SW_INTERNAL_H */
