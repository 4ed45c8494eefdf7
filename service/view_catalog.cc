#include "service/view_catalog.h"

#include <algorithm>
#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/logging/log.h"
#include "service/model_meshes.h"

namespace afford {
namespace {

// Stored views are current when made with the same options from the same mesh.
std::string ViewsKey(const std::string& options_key, const storage::ModelRecord& model) {
  return absl::StrCat(options_key, " mesh=", model.mesh_sha256, " scale=", model.scale_to_m);
}

std::vector<Eigen::Vector3d> StableUps(const storage::ModelRecord& model) {
  std::vector<Eigen::Vector3d> ups;
  for (const storage::StablePoseRecord& pose : model.stable_poses) ups.push_back(pose.up);
  return ups;
}

std::shared_ptr<const CatalogEntry> MakeEntry(const storage::ModelRecord& model, ModelViews views,
                                              TriangleMesh mesh) {
  auto entry = std::make_shared<CatalogEntry>();
  entry->model_id = model.id;
  entry->name = model.name;
  entry->views = std::make_shared<const ModelViews>(std::move(views));
  std::vector<Rgb> colours = SurfaceColours(model, mesh);
  if (!colours.empty())
    entry->vertex_colours = std::make_shared<const std::vector<Rgb>>(std::move(colours));
  entry->mesh = std::make_shared<const TriangleMesh>(std::move(mesh));
  entry->stable_ups = StableUps(model);
  for (const storage::StablePoseRecord& pose : model.stable_poses) {
    entry->stable_probabilities.push_back(pose.probability);
  }
  entry->stable_pose_groups = std::make_shared<const std::vector<StablePoseGroup>>(
      GroupStablePoses(entry->stable_ups, entry->stable_probabilities));
  entry->measures = MeasureModel({entry->views.get(), entry->stable_ups,
                                  entry->stable_probabilities, entry->stable_pose_groups});
  return entry;
}

}  // namespace

ViewCatalog::ViewCatalog(storage::ModelStore* store, ViewOptions options, bool make_views)
    : store_(store),
      options_(options),
      options_key_(ViewOptionsKey(options)),
      make_views_(make_views) {}

ViewCatalog::~ViewCatalog() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

absl::Status ViewCatalog::Start() {
  if (options_.threads == 0) return absl::OkStatus();
  absl::StatusOr<std::vector<storage::ModelRecord>> models = store_->ListModels("");
  if (!models.ok()) return models.status();
  for (const storage::ModelRecord& summary : *models) {
    absl::StatusOr<storage::ModelRecord> model = store_->GetModel(summary.name, true);
    if (!model.ok()) return model.status();
    absl::StatusOr<storage::ModelViewsRecord> stored = store_->GetModelViews(model->id);
    if (stored.ok() && stored->params_key == ViewsKey(options_key_, *model)) {
      absl::StatusOr<ModelViews> views = DeserializeModelViews(stored->data);
      absl::StatusOr<TriangleMesh> mesh = ImportStoredMesh(*model);
      if (views.ok() && mesh.ok()) {
        ready_[model->name] = MakeEntry(*model, std::move(*views), std::move(*mesh));
        continue;
      }
      Log(LogLevel::kWarning).With("model", model->name)
          << "views of '" << model->name << "' are unreadable ("
          << (views.ok() ? mesh.status() : views.status()).message() << "); making them again";
    }
    queue_.push_back(model->name);
  }
  if (make_views_) worker_ = std::thread(&ViewCatalog::Work, this);
  return absl::OkStatus();
}

void ViewCatalog::ModelChanged(const std::string& name) {
  if (options_.threads == 0 || !make_views_) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ready_.erase(name);
    failed_.erase(name);
    if (std::find(queue_.begin(), queue_.end(), name) == queue_.end()) queue_.push_back(name);
  }
  changed_.notify_all();
}

std::vector<std::shared_ptr<const CatalogEntry>> ViewCatalog::Ready() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<const CatalogEntry>> out;
  out.reserve(ready_.size());
  for (const auto& [name, entry] : ready_) out.push_back(entry);
  return out;
}

std::optional<std::vector<std::string>> ViewCatalog::NotReady() const {
  if (options_.threads == 0) return std::nullopt;
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> out(queue_.begin(), queue_.end());
  if (!working_on_.empty()) out.push_back(working_on_);
  for (const auto& [name, why] : failed_) out.push_back(name);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::string ViewCatalog::StateOf(const std::string& name) const {
  if (options_.threads == 0) return "off";
  std::lock_guard<std::mutex> lock(mutex_);
  if (ready_.count(name) > 0) return "ready";
  if (auto it = failed_.find(name); it != failed_.end()) return "failed: " + it->second;
  return "pending";
}

int ViewCatalog::ColouredVertices(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = ready_.find(name);
  if (it == ready_.end() || !it->second->vertex_colours) return 0;
  return static_cast<int>(it->second->vertex_colours->size());
}

std::optional<std::string> ViewCatalog::BeingMade() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (working_on_.empty()) return std::nullopt;
  return working_on_;
}

int ViewCatalog::Abandoned() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return abandoned_;
}

bool ViewCatalog::WaitIdle(std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return changed_.wait_for(lock, timeout,
                           [&] { return stopping_ || (queue_.empty() && working_on_.empty()); });
}

void ViewCatalog::Work() {
  while (true) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      working_on_.clear();
      changed_.notify_all();
      changed_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      working_on_ = queue_.front();
      queue_.pop_front();
    }
    const std::string name = working_on_;
    if (absl::Status made = MakeViews(name); !made.ok()) {
      Log(LogLevel::kWarning).With("model", name) << "views of '" << name << "' failed: " << made;
      std::lock_guard<std::mutex> lock(mutex_);
      failed_[name] = std::string(made.message());
    }
  }
}

absl::Status ViewCatalog::MakeViews(const std::string& name) {
  absl::StatusOr<storage::ModelRecord> model = store_->GetModel(name, true);
  if (absl::IsNotFound(model.status())) return absl::OkStatus();  // deleted meanwhile
  if (!model.ok()) return model.status();
  absl::StatusOr<TriangleMesh> mesh = ImportStoredMesh(*model);
  if (!mesh.ok()) return mesh.status();
  const auto start = std::chrono::steady_clock::now();
  // Stopped when shutting down, and when the model is deleted or replaced meanwhile (it is then
  // queued again: the queued run makes the current mesh's views, or finds it gone).
  bool changed = false;
  absl::StatusOr<ModelViews> views = RenderModelViews(*mesh, options_, nullptr, [&] {
    std::lock_guard<std::mutex> lock(mutex_);
    changed = std::find(queue_.begin(), queue_.end(), name) != queue_.end();
    return stopping_ || changed;
  });
  if (absl::IsCancelled(views.status())) {
    if (changed) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++abandoned_;
    }
    return absl::OkStatus();
  }
  if (!views.ok()) return views.status();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  storage::ModelViewsRecord record;
  record.model_id = model->id;
  record.params_key = ViewsKey(options_key_, *model);
  record.data = SerializeModelViews(*views);
  record.seconds = seconds;
  absl::Status stored = store_->PutModelViews(record);
  if (absl::IsNotFound(stored)) return absl::OkStatus();  // deleted meanwhile
  if (!stored.ok()) return stored;

  const std::shared_ptr<const CatalogEntry> entry =
      MakeEntry(*model, std::move(*views), std::move(*mesh));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // Changed again while we worked: the queued run will make the current views.
    if (std::find(queue_.begin(), queue_.end(), name) == queue_.end()) ready_[name] = entry;
  }
  Log().With("model", name) << "views of '" << name << "' ready (" << entry->views->views.size()
                            << " views, " << static_cast<int>(seconds * 1000) << " ms)";
  return absl::OkStatus();
}

}  // namespace afford
