// Internal interfaces of the design pipeline (design_pipeline.cpp: runDesign, reports, outputs;
// design_optimisation.cpp: the stage sequence on one model). Model units.
#pragma once
#include <memory>
#include <string>

#include "weft/design_pipeline.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/sim/weave_model.hpp"

namespace weft {
class SurfaceQuery;
}

namespace weft::pipeline {

// Monotonic wall clock in seconds.
double now();

// Stage reports to and from their report.json / checkpoint form.
nlohmann::json stageJson(const StageReport& s);
StageReport stageFromJson(const nlohmann::json& j);
nlohmann::json separationJson(const StageSeparation& s);
StageSeparation separationFromJson(const nlohmann::json& j);
nlohmann::json stage3Json(const DesignRun& run);
nlohmann::json stageReportsJson(const DesignRun& run);

// A finished stage's outcome into its report (its simFit comes from recordFit); cpu0 = the
// process CPU seconds when the stage started.
void reportStage(StageReport& rep, const inverse::StageResult& r, double cpu0);
// The report's sim_fit from the design's current ribbons.
void recordFit(DesignRun& run, const SurfaceQuery& surface, StageReport& st);
// Copies the model's state into the design (ribbons, crossings, p, x) under the stage name.
void captureModel(DesignRun& run, const sim::WeaveModel& model, const std::string& stage);
// Restores a saved state exactly: the reference frames first, then x (angles are relative to them).
void restoreState(sim::WeaveModel& model, const Design& d);
// The model of the network with the options' material, resolution and (variable) widths.
std::unique_ptr<sim::WeaveModel> buildModel(const RibbonNetwork& net, const DesignOptions& o, double width,
                                            double thickness, int threads);

// Stages I, II, flipping, III and the fit refinement as the options ask (design_optimisation.cpp).
void runOptimisation(DesignRun& run, const DesignOptions& o, double width, double thickness, Progress* progress);

}  // namespace weft::pipeline
