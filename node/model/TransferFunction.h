// The scene's transfer function: colour c(s) and extinction tau(s) per world unit.
// Opacity alpha(s) is piecewise linear between control points (ParaView semantics) and means the
// opacity accumulated over unit_distance d, so tau(s) = -ln(1 - alpha(s)) / d ("opacity" semantics)
// or tau = alpha / d ("attenuation": VTK's unstructured mappers). Because -ln(1-alpha) is not linear,
// tau is represented by a piecewise-linear tau~ on a refined breakpoint set (relative error <= 1e-4);
// tau~ is *the* model: counts, kernels and the reference ray caster all use the same tables.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "pbvr/Settings.hpp"

namespace pbvr {

// Parses scene["transfer_function"]; `sceneDir` resolves a relative "preset" path. Keys:
// RGBPoints, Points, range, unit_distance, opacity_semantics, preset, ColorSpace, color_range,
// NanColor, nan.
// Throws UsageError naming the key at fault ("transfer_function.Points[5]: ...").
TransferFunctionSpec ParseTransferFunction(const nlohmann::json& tf, const std::string& sceneDir);

// The arrays the kernels read (plain structs of arrays, float).
// A uniform search grid over [xs[0], xs[n-1]] (device::Breakpoints): per cell, the interior
// breakpoints below it and in it. Empty (binary search) where a cell would hold more than 255.
struct SegmentGrid {
  std::vector<int32_t> cells;
  float lo = 0, invH = 0;
};
SegmentGrid MakeSegmentGrid(const std::vector<float>& xs);

struct TransferTables {
  std::vector<float> tauS, tauV;   // breakpoints s (ascending) and tau~ (>= 0, finite); clamped outside
  std::vector<float> colS, colRGB; // breakpoints s (ascending) and RGB (3 per point, in [0,1])
  std::vector<float> tauMaxSparse; // range-max table of tauV: row k holds max tauV[i .. i + 2^k - 1]
  SegmentGrid tauGrid, colGrid;    // uniform search grids over tauS and colS (device::Breakpoints)
};

class TransferFunction {
 public:
  // Maps the spec onto the data range [fieldLo, fieldHi] (used when spec.range is absent). With a
  // colour field (its range given), the colour map is mapped onto spec.colorRange or that range.
  TransferFunction(const TransferFunctionSpec& spec, double fieldLo, double fieldHi,
                   std::optional<std::array<double, 2>> colorFieldRange = std::nullopt);

  double Tau(double s) const;                        // tau~(s), per world unit
  std::array<double, 3> Colour(double s) const;      // RGB in [0,1]
  double MaxTau(double lo, double hi) const;         // max of tau~ over [lo, hi] (exact, O(log n))
  double MinTau(double lo, double hi) const;         // min of tau~ over [lo, hi] (exact)
  // Closed, disjoint, ascending intervals outside which tau~ = 0 (+-inf at a clamped positive end):
  // a cell whose range meets none of them is invisible (a cheap, conservative range check).
  const std::vector<std::array<float, 2>>& Support() const { return support_; }
  bool MayBeVisible(float lo, float hi) const {
    for (const auto& s : support_)
      if (lo <= s[1] && hi >= s[0]) return true;
    return false;
  }
  const TransferTables& Tables() const { return tables_; }
  std::array<double, 2> Range() const { return range_; }
  std::array<double, 2> ColourRange() const { return colourRange_; }  // = Range() without a colour field
  std::array<double, 3> NanColour() const { return nanColour_; }
  NanMode Nan() const { return nan_; }

 private:
  TransferTables tables_;
  std::vector<std::array<float, 2>> support_;
  void BuildSupport();
  std::array<double, 2> range_{0, 1}, colourRange_{0, 1};
  std::array<double, 3> nanColour_{1, 1, 0};
  NanMode nan_ = NanMode::kError;
};

}  // namespace pbvr
