// The kernel headers (node/kernels/*.h) compiled as C++ in namespace pbvr::device: the same maths the
// OpenCL kernels run, for setup code and tests.
#pragma once
#include <Random123/philox.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace pbvr::device {
using std::ceil;
using std::exp;
using std::fabs;
using std::floor;
using std::fmax;
using std::fmin;
using std::lgamma;
using std::log;
using std::max;
using std::min;
using std::sqrt;
#include "node/kernels/CellShape.h"
#include "node/kernels/CellView.h"
#include "node/kernels/FragmentPack.h"
#include "node/kernels/PassSampling.h"
#include "node/kernels/PoissonSample.h"
#include "node/kernels/Random.h"
#include "node/kernels/TetraRefinement.h"
#include "node/kernels/TransferLookup.h"
#include "node/kernels/ViewParams.h"
}  // namespace pbvr::device
