// The colour of a particle from a second array (scene key "color_field"): the host builds this
// variant of the program with -DPBVR_COLOR_FIELD (and -DPBVR_COLOR_CELLS=1 for cell data). The
// colour array is interpolated at the particle with the same shape functions as the opacity field;
// the density (counts, thinning, culling) never reads it. A NaN colour value ("nan": "color") gets
// the NanColor stored after the colour table's last breakpoint (colRGB[3 nCol .. 3 nCol + 2]).
#ifndef PBVR_COLOUR_FIELD_H
#define PBVR_COLOUR_FIELD_H
#include "CellShape.h"
#include "TransferLookup.h"

#ifdef PBVR_COLOR_FIELD
// Colour-field value of the reference point (r, s, t) of a hex or wedge with node values cv.
PBVR_FN float IsoparametricColour(int kind, const float* cv, float r, float s, float t) {
  float N[8], dN[24];
  int n = kind == PBVR_KIND_WEDGE ? 6 : 8;
  if (kind == PBVR_KIND_WEDGE) WedgeShape(r, s, t, N, dN); else HexShape(r, s, t, N, dN);
  float f = 0.0f;
  for (int i = 0; i < n; ++i) f += N[i] * cv[i];
  return f;
}

// NanColor where the colour value is NaN.
PBVR_FN float NanColourChannel(Breakpoints col, const PBVR_GLOBAL float* rgb, float cs, float c, int k) {
  return cs == cs ? c : rgb[3 * col.n + k];
}
#endif

#endif
