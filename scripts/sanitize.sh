#!/usr/bin/env bash
# The library's tests under AddressSanitizer and UndefinedBehaviorSanitizer, built with clang in
# build-sanitize (after scripts/setup.sh; scripts/fuzz.sh builds its targets in the same tree).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/configure_sanitize.sh
echo "building the sanitizer build with clang (log in build-sanitize.log)"
# test_evaluation is the evaluation harness's (shapes, metrics, baselines), not the library's: the normal
# build runs it, and leaving it out here saves its compilation under the sanitizers
cmake --build build-sanitize -j "$(nproc)" --target test_stages test_end_to_end \
  >> build-sanitize.log 2>&1 || { tail -n 50 build-sanitize.log; exit 1; }
cd build-sanitize
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# everything but the long end-to-end comparisons, the memory measurements (ASan changes them) and the
# two pipeline tests that run the same 2-directional scan four and five times (300 to 365 s each under
# the sanitizers, the same code paths as the shorter interface and robustness tests), which the normal
# build runs; and the choice of L1 frames on a heavily noisy scan (152 s under the sanitizers: two runs of
# 1,500 points whose L1 fits LocalFrame.RobustFitRejectsOutliers runs here on its own); and the runs of the
# similar samples' merge (kernel fits of hundreds of samples per patch: minutes under the sanitizers; the
# weighing of the lenders, SimilarPatchesWeighByTheirFieldsDifference, 698 s in session 29's CI; the
# propagation from seeds, TwinsPropagatedFromSeeds, two merges),
# whose pure functions SimilarSamples.InvariantDescriptor* and BestOrientation* run here); and the two
# longest stage comparisons (42 and 18 s in the normal build: the search and the fine fields on
# sinusoids of 12,000 and 6,000 points), whose code SimilaritySearch.RangeQueryAgreesWith* and
# PatchSynthesis.KernelHeights* run here on smaller inputs; and estimate_super_resolution_parameters()'s
# round trip (two default runs, with the merge since session 35, and an estimate: 434 s under the
# sanitizers); and the multi-scan runs (MultiScan.*, end to end; OtherScansLendTheirPatches..., 680 s under
# the sanitizers in session 48, passed), whose code BadOtherScansAreRefusedWithTheirIndex and
# PropagationAcrossScans... run here; and the two interface tests that run a default run only to watch its progress and its
# input (ProgressIsMonotoneAndReachesOne, InputIsNotModified: 130 s each under the sanitizers in session
# 36's CI), whose default run, the merge included, ReportAndOrientedOutput runs here; the kernel choice's two
# comparisons on sinusoid scans (ChosenKernelIsLongerThanTheOldGridsEnd..., 324 s under the sanitizers,
# SimilarPatchesNeverMakeTheKernelFieldWorse, 72 s, in session 38's CI), whose choose_kernel() and
# kernel_field() KernelHeightsBeatTheLocalPlane... runs here; and two interface tests whose runs are long
# under the sanitizers and whose code the others run (ParametersInAnyOrderAndPointSet3Maps, five runs for
# the order of named parameters and Point_set_3's maps, 316 s in session 38's CI;
# MergeIsOffWhereTheScanHasNoDetail, three runs, whose probe every default run here makes); and the
# merge's refusal at the stage level (LookAlikesAreRefusedAndTheMergeDoesNotHurt, 142 s under the
# sanitizers in session 41's CI), whose code MergeIsRefusedWhereTheSimilarPatchesAreLookAlikes runs here
# through the whole pipeline; and the three robustness runs on a flat plane, duplicated points and far outliers
# (FlatPlaneIsProcessed, DuplicatedPointsAreProcessed, FarOutliersAreProcessed: default runs whose inputs
# plane.xyz, duplicates.xyz and outliers.xyz of the fuzz corpus give fuzz_pipeline, which scripts/fuzz.sh runs
# under the same sanitizers) and the merge's refusal on look-alikes through the pipeline
# (MergeIsRefusedWhereTheSimilarPatchesAreLookAlikes, 28 s in the normal build: the merge's code runs in
# ReportAndOrientedOutput here), left out in session 49 for CI's 45 minutes (the whole CI took 3,410 s at
# session 48's stop); and test_evaluation, not built here
ctest --output-on-failure -j 2 --timeout 900 \
  -E "SimilarPatchesLieWholePeriodsApart|SuperResolvedHeightsBeatTheLowResolutionOnes|TexturedTorus|EndToEnd|DefaultRun|SimilarSamples.Merged|SimilarSamples.SimilarPatchesWeigh|SimilarSamples.TwinsPropagated|MergedSimilarSamples|PeakMemory|^tool$|example|benchmark|table2|IdenticalForOneAndTwoThreadsAndSequential|EstimatedParametersGivenBackGiveTheSameOutput|SameResultFarFromTheOriginAndAtAnyScale|FramesAreL1UnderHeavyNoiseOnly|ProgressIsMonotoneAndReachesOne|InputIsNotModified|ChosenKernelIsLongerThanTheOldGridsEnd|SimilarPatchesNeverMakeTheKernelFieldWorse|ParametersInAnyOrderAndPointSet3Maps|MergeIsOffWhereTheScanHasNoDetail|MultiScan|OtherScansLendTheirPatches|LookAlikesAreRefusedAndTheMergeDoesNotHurt|FlatPlaneIsProcessed|DuplicatedPointsAreProcessed|FarOutliersAreProcessed|MergeIsRefusedWhereTheSimilarPatchesAreLookAlikes|test_evaluation_NOT_BUILT"
