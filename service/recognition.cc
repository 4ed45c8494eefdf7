#include "service/recognition.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "absl/strings/str_cat.h"
#include "core/affordance/observed_shape.h"
#include "core/base/status_macros.h"
#include "core/render/recognition_overlay.h"
#include "service/affordance_state.h"

namespace afford {
namespace {

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// The ready models the request may match, and the asked-for ones that have no views yet.
absl::Status SelectModels(storage::ModelStore& store, const ViewCatalog& catalog,
                          const std::vector<std::string>& names,
                          std::vector<std::shared_ptr<const CatalogEntry>>& selected,
                          std::vector<std::string>& without_views) {
  std::map<std::string, std::shared_ptr<const CatalogEntry>> ready;
  for (auto& entry : catalog.Ready()) ready[entry->name] = entry;
  if (names.empty()) {
    // Every model: the catalogue knows them all (listing the store in every frame is slow).
    if (std::optional<std::vector<std::string>> not_ready = catalog.NotReady()) {
      for (auto& [name, entry] : ready) selected.push_back(entry);
      without_views = std::move(*not_ready);
      return absl::OkStatus();
    }
  }
  std::vector<std::string> wanted = names;
  if (wanted.empty()) {
    ASSIGN_OR_RETURN(const std::vector<storage::ModelRecord> all, store.ListModels(""));
    for (const storage::ModelRecord& m : all) wanted.push_back(m.name);
  }
  std::sort(wanted.begin(), wanted.end());
  wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
  for (const std::string& name : wanted) {
    if (auto it = ready.find(name); it != ready.end()) {
      selected.push_back(it->second);
      continue;
    }
    if (!names.empty()) {  // an unknown name is the caller's mistake
      absl::StatusOr<storage::ModelRecord> model = store.GetModel(name, false);
      if (!model.ok()) return model.status();
    }
    without_views.push_back(name);
  }
  return absl::OkStatus();
}

}  // namespace

std::vector<ObjectAffordanceResult> AffordancesInPose(const storage::ModelRecord& model,
                                                      const Eigen::Matrix3d& frame_from_model,
                                                      const Eigen::Vector3d& up_in_frame,
                                                      std::optional<int> stable_pose) {
  std::vector<Eigen::Vector3d> ups;
  for (const storage::StablePoseRecord& pose : model.stable_poses) ups.push_back(pose.up);
  return afford::AffordancesInPose(ResolveModelAffordances(model), ups, frame_from_model,
                                   up_in_frame, stable_pose);
}

namespace {

// The AcceptanceOptions bounds a fit fails, in words.
std::string Contradicted(double model_support, const AcceptanceOptions& acceptance) {
  return absl::StrCat("the frame contradicts it: support ", absl::SixDigits(model_support), " < ",
                      acceptance.min_model_support);
}
std::string ExplainsTooLittle(double cluster_explained, const AcceptanceOptions& acceptance) {
  return absl::StrCat("explains too little of it: ", absl::SixDigits(cluster_explained), " < ",
                      acceptance.min_cluster_explained);
}
std::string BelowMinimumScore(const AcceptanceOptions& acceptance) {
  return absl::StrCat("below the minimum score ", acceptance.min_score);
}

// Why a cluster got no answer, in words, from the best hypothesis tried on it and the reason
// recognition recorded when it refused it.
std::string RefusalReason(const std::optional<ObjectHypothesis>& best, Refusal refusal,
                          const std::string& model, const AcceptanceOptions& acceptance,
                          bool no_models, double confidence, const AnswerBounds& bounds,
                          const std::optional<ColourAgreement>& colour) {
  if (no_models) return "no model with recognition views to compare with";
  if (!best) return "no model view matched it";
  const std::string fit =
      absl::StrCat(model, " fitted best (score ", absl::SixDigits(best->score), ")");
  switch (refusal) {
    case Refusal::kContradicted:
      return absl::StrCat(fit, " but ", Contradicted(best->model_support, acceptance));
    case Refusal::kSinks:
      return absl::StrCat(fit, " but its pose sinks more than ", acceptance.max_sink_m,
                          " m into the support");
    case Refusal::kPartNotResting:
      return absl::StrCat(fit,
                          " but only on a part of the cluster that does not rest on the support");
    case Refusal::kExplainsTooLittle:
      return absl::StrCat(fit, " but ", ExplainsTooLittle(best->cluster_explained, acceptance));
    case Refusal::kLowScore:
      return absl::StrCat(fit, " ", BelowMinimumScore(acceptance));
    case Refusal::kUnsure:
      return absl::StrCat(fit, " but is not sure enough: confidence ", absl::SixDigits(confidence),
                          " < min_confidence ", bounds.min_confidence);
    case Refusal::kColourDisagrees:
      if (!colour) break;
      return absl::StrCat(fit, " but the frame's colours are not its: ", colour->agreeing, " of ",
                          colour->compared, " pixels of its surface have its colour (",
                          absl::SixDigits(colour->share()), " < min_colour_agreement ",
                          bounds.min_colour_agreement, ")");
    case Refusal::kSizeDiffers:
      return absl::StrCat(fit, " but is not the object's size: the model fits it best scaled by ",
                          absl::SixDigits(best->fitted_scale), " (more than ",
                          acceptance.max_scale_error * 100, "% from its own)");
    case Refusal::kNone:
      break;
  }
  return fit;
}

// Why `rival` was not the answer on a cluster where `best` (named `best_model`) was tried: the
// bound it fails, or the better fit's score.
std::string RivalReason(const RivalFit& rival, const ObjectHypothesis& best,
                        const std::string& best_model, const AcceptanceOptions& acceptance) {
  if (rival.model_support < acceptance.min_model_support)
    return Contradicted(rival.model_support, acceptance);
  if (rival.cluster_explained < acceptance.min_cluster_explained)
    return ExplainsTooLittle(rival.cluster_explained, acceptance);
  if (rival.score < acceptance.min_score) return BelowMinimumScore(acceptance);
  return absl::StrCat(best_model, " fitted better (score ", absl::SixDigits(best.score), ")");
}

std::vector<OtherFit> OtherFits(const ObjectHypothesis& best,
                                const std::vector<std::string>& model_names,
                                const AcceptanceOptions& acceptance) {
  std::vector<OtherFit> out;
  for (const RivalFit& rival : best.rivals) {
    out.push_back({model_names[rival.model], rival.score, rival.model_support,
                   rival.cluster_explained,
                   RivalReason(rival, best, model_names[best.model], acceptance)});
  }
  return out;
}

}  // namespace

UnknownObject DescribeUnknown(const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
                              int cluster, std::vector<int> pixels, const ClusterOutcome& outcome,
                              const std::vector<std::string>& model_names,
                              const AcceptanceOptions& acceptance, bool no_models,
                              const AnswerBounds& bounds, std::optional<ColourAgreement> colour) {
  const std::optional<ObjectHypothesis>& best_tried = outcome.best_tried;
  const std::string resembled = best_tried ? model_names[best_tried->model] : std::string();
  UnknownObject u;
  u.cluster = cluster;
  u.pixels = std::move(pixels);
  u.support = segmentation.SupportOf(cluster);
  std::vector<Eigen::Vector3f> points;
  points.reserve(u.pixels.size());
  u.x_min_px = u.y_min_px = std::numeric_limits<int>::max();
  u.x_max_px = u.y_max_px = -1;
  for (const int pixel : u.pixels) {
    const Eigen::Vector3f& p = cloud.points[pixel];
    points.push_back(p);
    u.height_m = std::max(u.height_m, static_cast<double>(u.support.SignedDistance(p)));
    const int x = pixel % cloud.width_px, y = pixel / cloud.width_px;
    u.x_min_px = std::min(u.x_min_px, x);
    u.y_min_px = std::min(u.y_min_px, y);
    u.x_max_px = std::max(u.x_max_px, x);
    u.y_max_px = std::max(u.y_max_px, y);
  }
  u.box = BoxOnSupport(points, u.support.normal.cast<double>());
  u.available_probability =
      PredictShapeAffordances(DefaultShapeAffordanceModel(),
                              MeasureObservedShape(points, u.support.normal, u.support.offset_m));
  if (best_tried) {
    u.resembled_model = resembled;
    u.resembled_score = best_tried->score;
    u.resembled_confidence =
        Confidence(ConfidenceFeaturesOf(*best_tried, segmentation.depth_noise_at_1m));
  }
  u.reason = RefusalReason(best_tried, outcome.refusal, resembled, acceptance, no_models,
                           u.resembled_confidence, bounds, colour);
  u.resembled_colour = colour;
  if (best_tried) u.other_fits = OtherFits(*best_tried, model_names, acceptance);
  return u;
}

absl::StatusOr<FrameResult> RecognizeFrame(storage::ModelStore& store, const ViewCatalog& catalog,
                                           ModelRecords& records, const FrameRequest& request) {
  const auto start = std::chrono::steady_clock::now();
  if (request.k_neighbours < 1 || request.k_neighbours > 100) {
    return absl::InvalidArgumentError(
        absl::StrCat("k_neighbours is ", request.k_neighbours, "; expected 1..100 (0: 5)"));
  }
  if (!(request.min_confidence >= 0 && request.min_confidence <= 1)) {
    return absl::InvalidArgumentError(absl::StrCat("min_confidence is ", request.min_confidence,
                                                   "; expected 0..1 (a probability)"));
  }
  if (!(request.min_colour_agreement >= 0 && request.min_colour_agreement <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("min_colour_agreement is ", request.min_colour_agreement,
                     "; expected 0..1 (a share of the surface seen; 0: no colour check)"));
  }
  if (request.max_objects < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_objects is ", request.max_objects, "; expected 0 (no limit) or more"));
  }
  ASSIGN_OR_RETURN(const DepthImage depth, DecodeDepthFrame(request.frame));
  const OrganizedCloud cloud = BackProject(depth, request.frame.camera);
  FrameResult result;
  std::vector<std::shared_ptr<const CatalogEntry>> models;
  RETURN_IF_ERROR(
      SelectModels(store, catalog, request.models, models, result.models_without_views));
  result.timings.decode_ms = MsSince(start);

  auto stage = std::chrono::steady_clock::now();
  absl::StatusOr<SceneSegmentation> segmentation = SegmentScene(cloud);
  result.timings.segment_ms = MsSince(stage);
  if (absl::IsFailedPrecondition(segmentation.status())) {  // no table: nothing rests on one
    result.timings.total_ms = MsSince(start);
    return result;
  }
  if (!segmentation.ok()) return segmentation.status();
  result.plane = segmentation->plane;
  result.depth_noise_at_1m = segmentation->depth_noise_at_1m;
  result.clusters = static_cast<int>(segmentation->clusters.size());

  stage = std::chrono::steady_clock::now();
  std::vector<RecognitionModel> recognition_models;
  std::vector<std::string> model_names;
  for (const auto& entry : models) {
    model_names.push_back(entry->name);
    recognition_models.push_back({entry->views.get(), entry->stable_ups,
                                  entry->stable_probabilities, entry->stable_pose_groups,
                                  entry->measures});
  }
  std::vector<ObjectHypothesis> hypotheses;
  std::vector<ClusterOutcome> outcomes;
  RecognitionOptions options;
  if (!recognition_models.empty()) {
    options.matching.descriptor = request.descriptor;
    options.matching.k_neighbours = request.k_neighbours;
    options.stacking.by_size = request.stacks_without_step;
    options.split.convex_parts = request.convex_parts;
    options.deadline = request.deadline;
    options.cancelled = request.cancelled;
    ASSIGN_OR_RETURN(hypotheses, RecognizeClusters(cloud, *segmentation, recognition_models,
                                                   options, nullptr, &outcomes));
  }
  result.timings.recognize_ms = MsSince(stage);

  stage = std::chrono::steady_clock::now();
  const double noise = segmentation->depth_noise_at_1m;
  // Clusters whose best answer was not of the model's size, less likely right than asked, or
  // not of the model's colour: they become unknown objects unless another answer stands on them.
  struct Doubtful {
    ObjectHypothesis hypothesis;
    Refusal refusal = Refusal::kUnsure;
    std::optional<ColourAgreement> colour;
  };
  std::map<int, Doubtful> doubtful;         // the best per cluster
  std::vector<Doubtful> doubtful_parts;     // the others: parts split off a cluster
  std::optional<ColourImage> colour_image;  // decoded when a model with colours is first checked
  std::vector<bool> named(segmentation->clusters.size(), false);
  // The first per cluster is its best: hypotheses are best first.
  auto put_aside = [&](const ObjectHypothesis& h, Refusal refusal,
                       const std::optional<ColourAgreement>& colour) {
    if (!doubtful.emplace(h.cluster, Doubtful{h, refusal, colour}).second)
      doubtful_parts.push_back({h, refusal, colour});
  };
  for (const ObjectHypothesis& h : hypotheses) {
    const ConfidenceFeatures evidence = ConfidenceFeaturesOf(h, noise);
    const double confidence = Confidence(evidence);
    // Not the object's size says more than unsure: it is checked first.
    if (std::abs(h.fitted_scale - 1) > options.acceptance.max_scale_error) {
      put_aside(h, Refusal::kSizeDiffers, std::nullopt);
      continue;
    }
    if (confidence < request.min_confidence) {
      put_aside(h, Refusal::kUnsure, std::nullopt);
      continue;
    }
    const CatalogEntry& entry = *models[h.model];
    std::optional<ColourAgreement> colour;
    if (!request.rgb_png.empty() && entry.vertex_colours) {
      if (!colour_image) {
        ASSIGN_OR_RETURN(colour_image,
                         DecodeColourImage(request.rgb_png, depth.width_px, depth.height_px));
      }
      const ColourCheckOptions check;
      colour = MeasureColourAgreement(*entry.mesh, *entry.vertex_colours, h.camera_from_object,
                                      request.frame.camera, depth, noise, *colour_image, check);
      if (!colour->measured(check)) colour.reset();
    }
    if (colour && colour->share() < request.min_colour_agreement) {
      put_aside(h, Refusal::kColourDisagrees, colour);
      continue;
    }
    if (request.max_objects > 0 && static_cast<int>(result.objects.size()) >= request.max_objects) {
      break;
    }
    absl::StatusOr<std::shared_ptr<const storage::ModelRecord>> found = records.Get(entry.name);
    if (absl::IsNotFound(found.status())) continue;  // deleted since the snapshot
    if (!found.ok()) return found.status();
    const storage::ModelRecord* record = found->get();
    RecognizedModelObject object;
    object.model_id = record->id;
    object.model = record->name;
    object.hypothesis = h;
    object.evidence = evidence;
    object.confidence = confidence;
    object.cluster_points = h.cluster_pixels;
    object.support = segmentation->SupportOf(h.cluster);
    std::vector<Eigen::Vector3d> ups;
    for (const auto& pose : record->stable_poses) ups.push_back(pose.up);
    object.stable_pose = MatchStablePose(h.camera_from_object, object.support.normal, ups);
    object.affordances =
        AffordancesInPose(*record, h.camera_from_object.linear(),
                          object.support.normal.cast<double>(), object.stable_pose);
    object.other_fits = OtherFits(h, model_names, options.acceptance);
    object.colour = colour;
    if (record->prediction) result.classifier_version = record->prediction->classifier_version;
    named[h.cluster] = true;
    result.objects.push_back(std::move(object));
  }
  outcomes.resize(segmentation->clusters.size());
  const AnswerBounds bounds{request.min_confidence, request.min_colour_agreement};
  auto describe = [&](int cluster, std::vector<int> pixels, const ClusterOutcome& outcome,
                      std::optional<ColourAgreement> colour) {
    return DescribeUnknown(cloud, *segmentation, cluster, std::move(pixels), outcome, model_names,
                           options.acceptance, recognition_models.empty(), bounds, colour);
  };
  for (size_t c = 0; c < outcomes.size(); ++c) {
    const int cluster = static_cast<int>(c);
    const auto unsure = doubtful.find(cluster);
    if (named[c]) {
      // What its answers left unexplained, and answers not sure enough, beside them.
      for (const std::vector<int>& part : outcomes[c].unexplained_parts) {
        UnknownObject u = describe(cluster, part, ClusterOutcome{}, std::nullopt);
        u.reason =
            "left over beside an answer on its cluster, which explains the rest; no model "
            "explained it";
        result.unknown_objects.push_back(std::move(u));
      }
      if (unsure != doubtful.end()) doubtful_parts.push_back(unsure->second);
      continue;
    }
    if (outcomes[c].answered && unsure == doubtful.end()) continue;  // beyond max_objects
    ClusterOutcome outcome = outcomes[c];
    std::optional<ColourAgreement> colour;
    if (unsure != doubtful.end()) {
      outcome.best_tried = unsure->second.hypothesis;
      outcome.refusal = unsure->second.refusal;
      colour = unsure->second.colour;
    }
    result.unknown_objects.push_back(describe(cluster, segmentation->clusters[c], outcome, colour));
  }
  for (const Doubtful& part : doubtful_parts) {
    if (!named[part.hypothesis.cluster]) continue;  // its whole cluster is unknown
    ClusterOutcome outcome;
    outcome.best_tried = part.hypothesis;
    outcome.refusal = part.refusal;
    result.unknown_objects.push_back(
        describe(part.hypothesis.cluster, part.hypothesis.pixels, outcome, part.colour));
  }
  std::stable_sort(result.unknown_objects.begin(), result.unknown_objects.end(),
                   [](const UnknownObject& a, const UnknownObject& b) {
                     return a.pixels.size() > b.pixels.size();
                   });
  result.timings.affordances_ms = MsSince(stage);
  if (request.overlay) {
    std::map<std::string, const CatalogEntry*> by_name;
    for (const auto& entry : models) by_name[entry->name] = entry.get();
    std::vector<OverlayObject> drawn;
    for (const RecognizedModelObject& o : result.objects) {
      OverlayObject d;
      d.mesh = by_name.at(o.model)->mesh.get();
      d.camera_from_object = o.hypothesis.camera_from_object;
      d.title =
          absl::StrCat(o.model, "  ", absl::SixDigits(o.hypothesis.score), "  ",
                       o.stable_pose ? absl::StrCat("pose ", *o.stable_pose) : "no stable pose");
      for (const ObjectAffordanceResult& a : o.affordances) {
        if (a.value.state == AffordanceState::kAvailable)
          d.available.push_back(AffordanceName(a.affordance));
        if (a.value.state == AffordanceState::kHidden)
          d.hidden.push_back(AffordanceName(a.affordance));
      }
      drawn.push_back(std::move(d));
    }
    std::vector<OverlayUnknown> unknown;  // grey, with what it resembled
    for (const UnknownObject& u : result.unknown_objects) {
      unknown.push_back({u.pixels, u.resembled_model.empty()
                                       ? std::string("unknown")
                                       : absl::StrCat("unknown (like ", u.resembled_model, " ",
                                                      absl::SixDigits(u.resembled_score), ")")});
    }
    ASSIGN_OR_RETURN(result.overlay_png, RenderRecognitionOverlay(depth, request.frame.camera,
                                                                  request.rgb_png, drawn, unknown));
  }
  result.timings.total_ms = MsSince(start);
  return result;
}

}  // namespace afford
