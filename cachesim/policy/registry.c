/*
** registry.c: the table of replacement policies, made from their one list.
**
** Each policy is a static const cs_policy_ops in a file of its own
** (policy/NAME.c, built on the engine template engine.inc, and for sets of
** up to 8 ways on packed.inc where the policy has a packed form).  Adding a
** policy means writing that file and adding its name to the one list in
** cachesim/CMakeLists.txt (octrace_cs_policy_names), which both builds the
** file and, through the generated header cs_policies.h, declares it and
** enters it in the table here; nothing else in cachesim names a policy.
** Lookups are by name, case-insensitive.  The first entry, LRU, is the
** default of a level that names no policy.
** cs_policy_names() lists the names for the messages of the config and
** sweep file readers that refuse an unknown policy.
*/
#include <stdio.h>
#include <strings.h>

#include "cs_internal.h"

/* CS_POLICIES(X), generated: X(name) for each policy, in the order
** `cachesim --policies` lists them.  X(name) declares cs_policy_<name>
** (defined in policy/name.c) and enters it in the table. */
#include "cs_policies.h"

#define CS_DECLARE(n) extern const cs_policy_ops cs_policy_##n;
CS_POLICIES(CS_DECLARE)
#define CS_ENTRY(n) &cs_policy_##n,
static const cs_policy_ops *const registry[] = { CS_POLICIES(CS_ENTRY) };

const cs_policy_ops *cs_policy_at(size_t i) {
  return i < sizeof registry / sizeof registry[0] ? registry[i] : NULL;
}

const cs_policy_ops *cs_policy_find(const char *name) {
  for (size_t i = 0; i < sizeof registry / sizeof registry[0]; i++)
    if (strcasecmp(registry[i]->name, name) == 0) return registry[i];
  return NULL;
}

const char *cs_policy_name(const cs_policy_ops *p) { return p ? p->name : "lru"; }
const char *cs_policy_summary(const cs_policy_ops *p) { return p ? p->summary : ""; }

void cs_policy_names(char *buf, size_t cap) {
  size_t n = 0;
  buf[0] = 0;
  for (size_t i = 0; cs_policy_at(i) && n + 1 < cap; i++) {
    int k = snprintf(buf + n, cap - n, "%s%s", i ? ", " : "", cs_policy_name(cs_policy_at(i)));
    if (k < 0) break;
    n += (size_t)k;
  }
}
