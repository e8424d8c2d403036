// The tests' child-process helper now lives in tools/testing/child_process.h,
// shared with the service benchmarks (one spawner for both).
#pragma once

#include "tools/testing/child_process.h"
