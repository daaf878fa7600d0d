// The speed/accuracy measurement (app/gui/speed_accuracy.h, `pliant tune`'s app/tune.h) on a
// real scanned molar crown with the standard probe: the reference reproduces itself
// exactly, the other options' errors are finite, non-negative and not below the reference's, and
// every option costs time.

#include "gui/speed_accuracy.h"

#include <gtest/gtest.h>

#include <filesystem>

#include <cmath>
#include <cstdio>
#include <string>

#include "gui/scenario_editor.h"
#include "pliant/curriculum/scenario.h"

namespace pliant::app::gui {
namespace {

TEST(SpeedAccuracyTest, StandardOptions) {
  const std::vector<ModelOption> options = StandardModelOptions();
  EXPECT_EQ(options.size(), 16u);  // 4 element counts x (linear + 3 co-rotational intervals)
  EXPECT_EQ(options.front().elements, 5);
  EXPECT_EQ(options.back().elements, 40);
  for (const ModelOption& o : options) {
    EXPECT_EQ(o.collide_every, 1);
    EXPECT_EQ(o.newton_iterations, 2);
  }
  // A rod that needs 16 elements; the scene's collision interval and Newton budget carried.
  const std::vector<ModelOption> bent = StandardModelOptions(16, 2, 3);
  ASSERT_EQ(bent.size(), 16u);
  EXPECT_EQ(bent.front().elements, 16);
  EXPECT_EQ(bent.back().elements, 80);
  EXPECT_EQ(bent.back().collide_every, 2);
  EXPECT_EQ(bent.back().newton_iterations, 3);
}

TEST(SpeedAccuracyTest, EveryOptionOfAScannedMolarAgainstTheReference) {
  // A real scan from ../shared/meshes (MIT licence): not in a bare clone, where this test skips.
  if (!std::filesystem::exists(std::string(PLIANT_SHARED_MESH_DIR) + "/molar_crown_fdi36.obj"))
    GTEST_SKIP() << "needs " << PLIANT_SHARED_MESH_DIR << "/molar_crown_fdi36.obj (../shared is not beside this clone)";
  // molar_crown_fdi36.obj: MIT, SJTUzhou/3D-Teeth-Reconstruction-from-Five-Intra-oral-Images.
  core::BakedMesh baked;
  ASSERT_TRUE(ImportAndBakeMesh(std::string(PLIANT_SHARED_MESH_DIR) + "/molar_crown_fdi36.obj", "mm",
                                {}, &baked).ok());
  ScenarioEditor editor;
  ASSERT_TRUE(editor.CreateNew("speed", baked, "dental_explorer", curriculum::ExerciseType::kExploration).ok());
  editor.Validate();  // no target yet: not valid, but the scene loads
  const auto loaded = editor.TakeLoaded();
  ASSERT_NE(loaded, nullptr);

  SpeedAccuracyOptions o;
  o.max_ticks = 1500;
  std::vector<double> progress;
  SpeedAccuracyResult r;
  const core::Status s = MeasureSpeedAccuracy(loaded->scene, o, &r, [&](double f) { progress.push_back(f); });
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(r.script, "standard probe");
  ASSERT_EQ(r.rows.size(), 17u);  // the 16 standard options and the reference
  EXPECT_EQ(progress.back(), 1.0);
  for (std::size_t i = 1; i < progress.size(); ++i) EXPECT_GE(progress[i], progress[i - 1]);
  EXPECT_GT(r.ticks, 800);  // the probe: ~0.3 s down, the press, 0.5 s hold, 0.3 s up
  EXPECT_LE(r.ticks, 1500);
  // The probe pressed: otherwise every error would be zero whatever the models do.
  EXPECT_GT(r.reference_contact_ticks, 100);
  EXPECT_GT(r.reference_peak_force_n, 0.1);
  ASSERT_GE(r.reference_row, 0);
  const SpeedAccuracyRow& ref = r.rows[static_cast<size_t>(r.reference_row)];
  EXPECT_TRUE(ref.reference);
  // The explorer's bent polyline needs 16 elements: the counts are 16, 20, 40, 80.
  EXPECT_EQ(MinimumElements(loaded->scene.spec.instrument.rod), 16);
  EXPECT_EQ(r.rows.front().option.elements, 16);
  // The reference: doubled from the preset's 24 elements, the last row. On this 1500-tick slice
  // the doubling reaches the 800-element cap, and the last step (768 -> 800, 0.38 %) is not a
  // doubling, so the panel says "not converged" and why (app/tune.h: only a doubling shows
  // convergence); the numbers are then against the 800-element run.
  EXPECT_EQ(r.reference_row, static_cast<int>(r.rows.size()) - 1);
  ASSERT_GE(r.reference.sequence.size(), 2u);
  EXPECT_EQ(r.reference.sequence.front().elements, 24);
  const int last = r.reference.sequence.back().elements;
  const int before = r.reference.sequence[r.reference.sequence.size() - 2].elements;
  // This slice, as measured (virtual time: the same on every machine): below 1 % only across the
  // step the cap shortened, which the rule does not count.
  EXPECT_FALSE(r.reference.converged);
  EXPECT_EQ(last, kMaxReferenceElements) << r.reference.note;
  EXPECT_NE(r.reference.note.find("not converged"), std::string::npos) << r.reference.note;
  EXPECT_EQ(before, 768);
  EXPECT_LT(r.reference.sequence.back().change, 0.01);
  EXPECT_NE(r.reference.note.find("not a doubling"), std::string::npos) << r.reference.note;
  EXPECT_EQ(ref.option.elements, r.reference.sequence.back().elements);
  EXPECT_EQ(ref.option.model, core::ToolModelKind::kCorotational);
  EXPECT_EQ(ref.option.refactor_every, 1);
  EXPECT_EQ(ref.option.collide_every, 1);
  EXPECT_EQ(ref.rms_force_error, 0.0);
  // The reference replaying its own poses reproduces its forces bit for bit.
  EXPECT_EQ(ref.force_error_n, 0.0);
  EXPECT_EQ(ref.max_force_error_n, 0.0);
  // The table, for the record (tick cost is this machine's wall time).
  for (const SpeedAccuracyRow& row : r.rows) {
    std::printf("  %3d %-12s refactor %2d  p50 %8.1f us  rms error %9.3f mN (%7.3f %%)  max %9.3f mN\n",
                row.option.elements, core::ToolModelKindName(row.option.model), row.option.refactor_every,
                1e-3 * static_cast<double>(row.tick_cost_p50_ns), 1e3 * row.force_error_n,
                100.0 * row.rms_force_error, 1e3 * row.max_force_error_n);
  }
  std::printf("  reference peak %.3f N over %lld ticks (%lld in contact)\n", r.reference_peak_force_n,
              static_cast<long long>(r.ticks), static_cast<long long>(r.reference_contact_ticks));
  int inexact = 0;
  for (const SpeedAccuracyRow& row : r.rows) {
    SCOPED_TRACE(std::to_string(row.option.elements) + " " +
                 core::ToolModelKindName(row.option.model) + " " + std::to_string(row.option.refactor_every));
    ASSERT_TRUE(row.error.empty()) << row.error;
    EXPECT_TRUE(row.eligible());  // finite, within the physical bound
    EXPECT_NEAR(row.rms_force_error, row.force_error_n / r.reference_rms_force_n, 1e-12);
    EXPECT_TRUE(std::isfinite(row.force_error_n));
    EXPECT_TRUE(std::isfinite(row.max_force_error_n));
    EXPECT_GE(row.force_error_n, ref.force_error_n);
    EXPECT_GE(row.max_force_error_n, row.force_error_n);  // max >= rms
    EXPECT_GT(row.tick_cost_p50_ns, 0);
    EXPECT_GE(row.tick_cost_p99_ns, row.tick_cost_p50_ns);
    EXPECT_NEAR(row.fraction_of_tick, row.tick_cost_p50_ns * 1e-9 * r.rate_hz, 1e-12);
    // A coarse option's error is far below the force itself (the same physics, discretised).
    EXPECT_LT(row.force_error_n, r.reference_peak_force_n);
    if (row.force_error_n > 0.0) ++inexact;
  }
  // The front is non-empty and the reference (error 0) is on it.
  EXPECT_FALSE(r.pareto.empty());
  EXPECT_TRUE(ref.pareto);
  // The 16-element linear rod is not the 80-element co-rotational one: the errors measure something.
  EXPECT_GE(inexact, 10);
}

}  // namespace
}  // namespace pliant::app::gui
