// The built-in demo: a procedurally generated mixed tet/hex/wedge mesh with an analytic field,
// and a scene for it (no files needed).
#pragma once
#include "node/mesh/MeshPartition.h"
#include "node/scene/Scene.h"

namespace pbvr {

// A hollow cylinder (annulus x height) of hexes, wedges and tets around the z axis carrying
// field "demo": two interleaved swirling lobes plus a hot ring.
MeshPartition MakeDemoMesh();
Scene MakeDemoScene();

}  // namespace pbvr
