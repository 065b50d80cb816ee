/*
** sanitizer.h: whether this build runs under a sanitizer that reserves
** shadow memory (AddressSanitizer or ThreadSanitizer).
**
** Tests that cap their own address space (RLIMIT_AS), so that a regressed
** allocation blow-up fails as an allocation error instead of exhausting
** the machine, leave the cap off in such builds: the shadow alone takes
** terabytes of address space.  Defines T_SHADOW_SANITIZER to 1 there.
*/
#ifndef OCTRACE_SANITIZER_H
#define OCTRACE_SANITIZER_H

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define T_SHADOW_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define T_SHADOW_SANITIZER 1
#endif
#endif

#endif
