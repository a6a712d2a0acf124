// GenerateProject's scalar parameters, one struct passed by value: the launch's batch of passes, its
// work plan's length and how it counts, and the sizes of the transfer tables whose arrays are the
// kernel's buffer arguments. Host and device must lay it out alike, so it holds only 32-bit ints and
// floats and 64-bit words (no vector types: OpenCL C aligns them to their size, C++ to their element),
// the 64-bit words first and the size a multiple of 8 with no padding anywhere. The host checks every
// offset at compile time (node/device/GenerateParamsLayout.h); a test checks the device's, and that
// the struct arrives by value byte for byte (tests/test_generate_params.cpp).
#ifndef PBVR_GENERATE_PARAMS_H
#define PBVR_GENERATE_PARAMS_H
#include "Portable.h"

#define PBVR_COUNT_POISSON 0   // countMode: a Poisson count per pass (CountMode::kPoisson)
#define PBVR_COUNT_ROUNDING 1  // countMode: the expected count rounded by eq. 9 (CountMode::kRounding)

typedef struct {
  // Stratified counts: the grid slots of the batch's passes in its first block of PBVR_PASS_BLOCK
  // passes ([0]) and, when it ends inside another block, in its last ([1]); blocks between are whole.
  pbvr_u64 edgeSlots[2];
  pbvr_u32 nWork;         // plan entries
  pbvr_u32 seed;          // the frame's random seed
  pbvr_u32 firstPass;     // the batch renders passes [firstPass, firstPass + passCount)
  pbvr_u32 passCount;
  pbvr_u32 epoch;         // the batch's epoch since the z-buffers' last fill (FragmentPack.h)
  pbvr_i32 countMode;     // PBVR_COUNT_POISSON or PBVR_COUNT_ROUNDING
  pbvr_i32 stratified;    // 1: stratified Poisson counts across passes (PassSampling.h); 0: independent
  pbvr_i32 hardCore;      // 1: thin to the hard-core bound of eq. 7
  pbvr_i32 subdivide;     // tetrahedra refined this many times (0 .. PBVR_MAX_SUBDIVIDE)
  pbvr_i32 cellScalars;   // 1: one scalar per cell; 0: per point
  pbvr_i32 nTau;          // tau~ breakpoints
  pbvr_i32 tauCells;      // tau~'s search grid (Breakpoints, TransferLookup.h): its cells, start, 1 / cell width
  float tauLo, tauInvH;
  pbvr_i32 nCol;          // colour breakpoints
  pbvr_i32 colCells;      // the colour breakpoints' search grid, as tau~'s
  float colLo, colInvH;
} GenerateParams;

#endif
