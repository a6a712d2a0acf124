// The kernel headers (node/device/kernels/*.h) compiled as C++ in namespace pbvr::device: the same maths the
// OpenCL kernels run, for setup code and tests.
#pragma once
#include <Random123/philox.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace pbvr::device {
using std::cbrt;
using std::ceil;
using std::exp;
using std::expm1;
using std::fabs;
using std::floor;
using std::fmax;
using std::fmin;
using std::lgamma;
using std::log;
using std::log1p;
using std::max;
using std::min;
using std::sqrt;
#include "node/device/kernels/CellShape.h"
#include "node/device/kernels/CellView.h"
#include "node/device/kernels/FragmentPack.h"
#include "node/device/kernels/GenerateParams.h"
#include "node/device/kernels/PassSampling.h"
#include "node/device/kernels/PassSequence.h"
#include "node/device/kernels/PoissonSample.h"
#include "node/device/kernels/PyramidShape.h"
#include "node/device/kernels/PoissonTail.h"
#include "node/device/kernels/Random.h"
#include "node/device/kernels/TetraRefinement.h"
#include "node/device/kernels/TransferLookup.h"
#include "node/device/kernels/ViewParams.h"
}  // namespace pbvr::device
