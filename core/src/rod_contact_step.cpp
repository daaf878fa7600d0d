#include "pliant/core/rod_contact_step.h"

#include <chrono>
#include <string>
#include <utility>

namespace pliant::core {

Status RodContactStep::Create(const LinearRod& rod, std::vector<CollisionObject> objects,
                              const RodContactStepDef& def, RodContactStep* out) {
  // 1. Objects: a body each and a valid material.
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].body == nullptr) {
      return Status::Error("contact step: object " + std::to_string(i) + " has no body");
    }
    const Status st = ValidateContactMaterial(objects[i].material);
    if (!st.ok()) return Status::Error("contact step: object " + std::to_string(i) + ": " + st.message());
  }
  if (def.collide_every < 1) {
    return Status::Error("contact step: \"collide_every\" must be >= 1 (got " +
                         std::to_string(def.collide_every) + ")");
  }
  // 2. Contact model, collider (same capacity) and filters.
  RodContactStep s;
  s.rod_ = &rod;
  s.def_ = def;
  s.def_.collision.max_contacts = def.contact.max_contacts;
  Status st = RodContactModel::Create(rod, def.contact, &s.contact_);
  if (!st.ok()) return st;
  st = s.collider_.Reset(rod.model().num_elements, static_cast<int>(objects.size()),
                         s.def_.collision);
  if (!st.ok()) return st;
  st = ForceFilter::Create(def.filter, &s.force_filter_);
  if (!st.ok()) return st;
  st = ForceFilter::Create(def.filter, &s.moment_filter_);
  if (!st.ok()) return st;
  s.state_ = s.contact_.MakeState();
  s.capsules_ = MakeRodCapsules(rod.model());
  for (const CollisionObject& o : objects) s.materials_.push_back(o.material);
  s.objects_ = std::move(objects);
  *out = std::move(s);
  return Status::Ok();
}

RodContactStepOutput RodContactStep::MakeOutput() const {
  RodContactStepOutput out;
  out.contacts.reserve(def_.contact.max_contacts);
  out.solve = contact_.MakeResult();
  out.predicted.Resize(rod_->model().num_nodes);
  return out;
}

void RodContactStep::Step(const Pose& handle, const NodalLoads& external_loads, double dt_s,
                          RodContactStepOutput* out) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  // 1. The predicted shape: this pose, last tick's contact forces.
  contact_.Predict(handle, external_loads, &state_, &out->predicted);
  const Clock::time_point t1 = Clock::now();
  // 2. Collide its capsules with the objects (every collide_every ticks; between, the last
  //    collision's contacts are re-measured on their tangent planes).
  capsules_.node_position_m = out->predicted.node_position_m;  // same size: copies, no allocation
  out->full_update = since_collision_ == 0 || since_collision_ >= def_.collide_every;
  since_collision_ = out->full_update ? 1 : since_collision_ + 1;
  if (out->full_update) {
    collider_.Collide(objects_, capsules_, &out->contacts, &out->collision);
  } else {
    UpdateContactsOnTangentPlanes(capsules_, &out->contacts);
  }
  const Clock::time_point t2 = Clock::now();
  // 3. Contact forces and rod together (a bad pose or dt is a flagged tick with zero force).
  contact_.Solve(handle, external_loads, out->contacts, materials_, dt_s, &state_, &out->solve);
  // 4. Smooth what the device renders.
  out->handle_force_n = force_filter_.Update(out->solve.handle_force_n);
  out->handle_moment_nm = moment_filter_.Update(out->solve.handle_moment_nm);
  const Clock::time_point t3 = Clock::now();
  out->collision_ns = out->full_update ? std::chrono::duration_cast<std::chrono::nanoseconds>(t2 - t1).count() : 0;
  out->solve_ns = std::chrono::duration_cast<std::chrono::nanoseconds>((t1 - t0) + (t3 - t2)).count();
}

void RodContactStep::Reset() {
  since_collision_ = 0;
  state_.Forget();
  collider_.Reset(rod_->model().num_elements, static_cast<int>(objects_.size()), def_.collision);
  force_filter_.Reset();
  moment_filter_.Reset();
}

void UpdateContactsOnTangentPlanes(const RodCapsules& rod, std::vector<RodContact>* contacts) {
  const int num_elements = static_cast<int>(rod.radius_a_m.size());
  for (RodContact& c : *contacts) {
    if (c.element < 0 || c.element >= num_elements) continue;  // the solve rejects it
    const double t = c.segment_t;
    const Eigen::Vector3d& a = rod.node_position_m[c.element];
    const Eigen::Vector3d& b = rod.node_position_m[c.element + 1];
    c.point_on_rod_m = a + t * (b - a);
    const double radius = (1.0 - t) * rod.radius_a_m[c.element] + t * rod.radius_b_m[c.element];
    c.penetration_depth_m = radius - c.normal.dot(c.point_on_rod_m - c.point_on_mesh_m);
  }
}

}  // namespace pliant::core
