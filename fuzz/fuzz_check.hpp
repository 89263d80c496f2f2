// Shared by the fuzz targets: a property that must hold for every input. A
// failed check prints what failed and aborts, which libFuzzer reports as a
// crash and saves the input (crash-<sha1>) for reproduction (docs/testing.md).
#pragma once

#include <cstdio>
#include <cstdlib>

#define CDPR_FUZZ_CHECK(cond)                                                                 \
  do {                                                                                        \
    if (!(cond)) {                                                                            \
      std::fprintf(stderr, "%s:%d: fuzz property violated: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                           \
    }                                                                                         \
  } while (false)
