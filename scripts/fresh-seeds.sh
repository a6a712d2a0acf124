#!/usr/bin/env bash
# Runs the statistical tests for fresh seeds ($PBVR_TEST_SEED = FIRST .. FIRST + N - 1; tests/StatTest.h)
# and reports, per test group, the seeds it failed for against its stated family-wise false-alarm
# rate (tests/README.md): the expected count N * rate and the binomial probability of seeing at
# least the observed count. A group "matches" where that probability is above 0.01.
#   scripts/fresh-seeds.sh [--seeds N] [--first FIRST] [--group NAME] [--out DIR]
# Defaults: N = 20, FIRST = the current Unix time (fresh), every group; results in DIR (default
# build/results/fresh-seeds/): one gtest XML per seed and group, and summary.md.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
seeds=20 first=$(date +%s) only="" out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) seeds=$2; shift 2 ;;
    --first) first=$2; shift 2 ;;
    --group) only=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "fresh-seeds.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
bin=build/tests/pbvr_tests
[ -x "$bin" ] || { echo "fresh-seeds.sh: $bin is missing: build the pbvr_tests target first" >&2; exit 2; }
out=${out:-build/results/fresh-seeds}
mkdir -p "$out"

# group | gtest filter | stated family-wise false-alarm rate per seed
groups=(
  "count-exactness|CountExactness.MonteCarloMeanAndVarianceArePoisson|1e-3"
  "pass-sampling|PassSampling.*|5e-4"
  "kernel-math|KernelMath.UniformTetrahedronIsUniform:KernelMath.PoissonMeanAndVariance|1.1e-3"
  "render-slab|E2E/HomogeneousSlab.*:E2EIndependentPasses/HomogeneousSlab.*:E2E/LinearFieldSlab.*:AttenuationSlab.*:SubdividedSlab.ChildrenRenderTheSameFieldAndCullByTheirOwnRange|1e-3"
  "deep-subdivision|SubdividedSlab.DeepSubdivisionIsNotDarker|1e-3"
  "render-cells|CubeDecompositions.*|1e-3"
  "repeated-frames|RepeatedFrames.ErrorTargetEstimateAgreesWithRayCastInEveryFrame|1e-3"
  "particle-prediction|ParticlePrediction.CubeOfTetsWithALinearRampMatchesTheAnalyticIntegral:ParticlePrediction.DrawnParticlesArePoissonWithThePredictedMean|2e-3"
  "accuracy|Meshes/Accuracy.ConvergedImageIsUnbiasedAndItsEstimateIsNotOptimistic/*|1e-3"
  "linear-majorant|LinearMajorant.HexCountsAreTheAnalyticIntegralWithFewCandidates:LinearMajorant.ParticlesFollowTauAcrossTheImage|2e-3"
  "converged-tiles|ConvergedTiles.EstimateAgreesWithErrorAgainstRayCastAndTilesStopEarly|1e-3"
  "colour-field|Kinds/ColourFieldSlab.*|6e-3"
  "camera-clipping|CameraClippingSlab.FarFocalPointRendersAsNearOne:CameraClippingSlab.CameraInsideRendersWhatLiesInFront|1e-3"
  "constant-field|ScaleInvariance.ConstantFieldWithoutRangeRendersTheFirstControlPoint|1e-3"
  # exact checks on random inputs (any seed must pass: rate 0)
  "random-inputs|LinearMajorant.LineBoundsTauTimesTheJacobianBoundOverTheRange:RayCast*.*:Splits/RayCast*.*:CellBvh.*:RayCellInterval.*:RayIntegrator.*:TetraRefinement.*:CountIntegral*.*:CellShape.*:WorkBalance.*:WorkPlan.*:SegmentGrid.*:TransferSupport.*:PassAverager.*:NearRefinement.BoxTestNeverHidesAWastefulCell:NearRefinement.RunFarFromTheEyeIsSkippedNearOneRefined|0"
  "seeded-renders|NanModes.*:Partition.PiecesAreSpatiallyCoherent:Partition.RenderOfPiecesEqualsRenderOfInput:ScaleInvariance.FieldScaleWithDataRange|0"
)

summary="$out/summary.md"
{
  echo "# Fresh seeds: $seeds seeds from $first ($(git rev-parse --short HEAD 2>/dev/null))"
  echo
  echo "| group | stated rate | seeds | failed seeds | expected | P(X >= failed) | matches | failing tests |"
  echo "|---|---|---|---|---|---|---|---|"
} > "$summary"

for g in "${groups[@]}"; do
  IFS='|' read -r name filter rate <<< "$g"
  [ -n "$only" ] && [ "$only" != "$name" ] && continue
  failed=0 failing=""
  for ((i = 0; i < seeds; ++i)); do
    seed=$((first + i))
    xml="$out/$name-$seed.xml"
    # An Open MPI session directory of its own: concurrent singletons sharing /tmp/ompi.* race on
    # creating and removing it ("orte_init failed"), which is no false alarm of the test.
    session=$(mktemp -d)
    OMPI_MCA_orte_tmpdir_base=$session PBVR_TEST_SEED=$seed nice -n 10 "$bin" --gtest_filter="$filter" \
      --gtest_output="xml:$xml" > "$out/$name-$seed.log" 2>&1
    rc=$?
    rm -rf "$session"
    if [ $rc -ne 0 ]; then
      failed=$((failed + 1))
      tests=$(grep -o '^\[  FAILED  \] [^ ,]*' "$out/$name-$seed.log" | sort -u | sed 's/^\[  FAILED  \] //' | tr '\n' ' ')
      failing="$failing seed $seed: ${tests:-rc $rc};"
    fi
    echo "$name seed $seed: rc $rc" >&2
  done
  read -r expected pvalue matches < <(/usr/bin/python3 - "$seeds" "$rate" "$failed" <<'PY'
import math, sys
n, p, k = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
tail = sum(math.comb(n, j) * p**j * (1 - p)**(n - j) for j in range(k, n + 1))
print(f"{n * p:.3g} {tail:.3g} {'yes' if tail > 0.01 else 'no'}")
PY
)
  echo "| $name | $rate | $seeds | $failed | $expected | $pvalue | $matches | ${failing:--} |" >> "$summary"
done
cat "$summary"
