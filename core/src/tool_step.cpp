#include "pliant/core/tool_step.h"

#include <cmath>
#include <string>
#include <utility>

namespace pliant::core {

const char* ToolModelKindName(ToolModelKind kind) {
  switch (kind) {
    case ToolModelKind::kLinear: return "linear";
    case ToolModelKind::kCorotational: return "corotational";
  }
  return "unknown";
}

Status ValidateToolStepDef(const ToolStepDef& def) {
  auto bad = [](const char* field, const std::string& rule, const std::string& got) {
    return Status::Error(std::string("simulation: \"") + field + "\" " + rule + " (got " + got + ")");
  };
  if (def.elements < 0 || def.elements > kMaxRodElements)
    return bad("elements", "must be 0 (the instrument's) or 1.." + std::to_string(kMaxRodElements),
               std::to_string(def.elements));
  if (def.collide_every < 1) return bad("collide_every", "must be >= 1", std::to_string(def.collide_every));
  if (def.newton_iterations < 1)
    return bad("newton_iterations", "must be >= 1", std::to_string(def.newton_iterations));
  if (def.refactor_every < 1) return bad("refactor_every", "must be >= 1", std::to_string(def.refactor_every));
  if (!(std::isfinite(def.margin_m) && def.margin_m >= 0.0))
    return bad("margin", "must be >= 0 m", std::to_string(def.margin_m));
  if (def.max_contacts < 1) return bad("max_contacts", "must be >= 1", std::to_string(def.max_contacts));
  if (!(std::isfinite(def.contact_patch_m) && def.contact_patch_m >= 0.0))
    return bad("contact_patch", "must be >= 0 m", std::to_string(def.contact_patch_m));
  if (!(std::isfinite(def.force_bound_n) && def.force_bound_n >= 0.0))
    return bad("force_bound", "must be >= 0 N", std::to_string(def.force_bound_n));
  if (!(std::isfinite(def.tangential_stiffness_ratio) && def.tangential_stiffness_ratio > 0.0))
    return bad("tangential_stiffness_ratio", "must be > 0", std::to_string(def.tangential_stiffness_ratio));
  if (def.model == ToolModelKind::kCorotational && def.scheme == ContactScheme::kStaggered)
    return Status::Error(
        "simulation: \"scheme\": \"staggered\" exists only for the linear model (the co-rotational "
        "model solves contact implicitly)");
  const Status st = ValidateForceFilterDef(def.filter);
  if (!st.ok()) return Status::Error("simulation: filter: " + st.message());
  return Status::Ok();
}

double PhysicalForceBound(const RodModel& rod, double max_hand_force_n) {
  double ei = 0.0;
  for (const ElementSection& s : rod.element_section)
    ei = std::max(ei, rod.youngs_modulus_pa * std::max(s.iy_m4, s.iz_m4));
  const double l = rod.length_m > 0.0 ? rod.length_m : 1.0;
  return std::max(0.0, max_hand_force_n) + 3.0 * ei / (l * l);
}

struct ToolStep::Impl {
  ToolStepDef def;
  double dt_s = 1e-3;
  RodModel model;
  // Linear model: factor once (the rod lives behind a pointer: the contact step keeps its address).
  std::unique_ptr<LinearRod> linear_rod;
  RodContactStep linear_step;
  NodalLoads no_loads;  // the haptic tick applies no external loads
  // Co-rotational model.
  std::unique_ptr<CorotationalRod> corotational_rod;
  CorotationalContactStep corotational_step;
  long ticks = 0;
  long full_updates = 0;
  long implausible = 0;
  // Distance fields baked for objects that came without one (def.collision kDistanceField).
  std::vector<std::unique_ptr<DistanceField>> fields;
};

ToolStep::ToolStep() = default;
ToolStep::~ToolStep() = default;
ToolStep::ToolStep(ToolStep&&) noexcept = default;
ToolStep& ToolStep::operator=(ToolStep&&) noexcept = default;

Status ToolStep::Create(const RodDef& rod, std::vector<CollisionObject> objects,
                        const ToolStepDef& def, double dt_s, ToolStep* out,
                        const ParallelFor& parallel_for) {
  // 1. Settings and the servo period.
  Status st = ValidateToolStepDef(def);
  if (!st.ok()) return st;
  if (!(std::isfinite(dt_s) && dt_s > 0.0 && dt_s <= 0.1))
    return Status::Error("tool step: servo period must be in (0, 0.1] s (got " + std::to_string(dt_s) + ")");
  auto impl = std::make_unique<Impl>();
  impl->def = def;
  impl->def.filter.dt_s = dt_s;
  impl->dt_s = dt_s;
  st = ValidateForceFilterDef(impl->def.filter);
  if (!st.ok()) return Status::Error("simulation: filter: " + st.message());

  // 2. The rod model (the scene may refine the instrument's element count).
  RodDef rod_def = rod;
  if (def.elements > 0) rod_def.elements = def.elements;
  // The co-rotational element carries torsion (12 DOF); "auto" means on for it.
  if (def.model == ToolModelKind::kCorotational) {
    if (rod_def.torsion == TorsionMode::kOff)
      return Status::Error("instrument: the co-rotational model needs torsion (\"torsion\": false given)");
    rod_def.torsion = TorsionMode::kOn;
  }
  st = CompileRod(rod_def, &impl->model);
  if (!st.ok()) return Status::Error("instrument: " + st.message());

  // 3. The distance fields the collision method needs (one bake per distinct body).
  if (def.collision == CollisionMethod::kDistanceField) {
    // The band must hold the rod's contact reach (FieldOptionsForRod); a field given narrower
    // would lose contacts silently.
    const DistanceFieldOptions field_options = FieldOptionsForRod(def.field, rod_def, def.margin_m);
    for (std::size_t i = 0; i < objects.size(); ++i) {
      CollisionObject& o = objects[i];
      if (o.field != nullptr && o.field->band_m() < field_options.band_m) {
        return Status::Error("simulation: object " + std::to_string(i) + ": its distance field's band (" +
                             std::to_string(o.field->band_m()) + " m) is narrower than the rod's contact reach (" +
                             std::to_string(field_options.band_m) + " m: largest radius plus margin)");
      }
      if (o.field != nullptr || o.body == nullptr || !o.body->closed) continue;
      for (std::size_t j = 0; j < i && o.field == nullptr; ++j) {
        if (objects[j].body == o.body) o.field = objects[j].field;
      }
      if (o.field != nullptr) continue;
      auto field = std::make_unique<DistanceField>();
      st = DistanceField::Bake(o.body->mesh, o.body->bvh, field_options, field.get(), parallel_for);
      if (!st.ok()) return Status::Error("simulation: " + st.message());
      o.field = field.get();
      impl->fields.push_back(std::move(field));
    }
  }

  // 4. The model the scene asks for and its contact step.
  if (def.model == ToolModelKind::kLinear) {
    impl->linear_rod = std::make_unique<LinearRod>();
    st = LinearRod::Create(impl->model, def.solver, impl->linear_rod.get());
    if (!st.ok()) return Status::Error("instrument: " + st.message());
    RodContactStepDef step_def;
    step_def.collision.margin_m = def.margin_m;
    step_def.collision.method = def.collision;
    step_def.collision.force_shading = def.force_shading;
    step_def.contact.max_contacts = def.max_contacts;
    step_def.contact.scheme = def.scheme;
    step_def.contact.tangential_stiffness_ratio = def.tangential_stiffness_ratio;
    step_def.contact.contact_patch_m = def.contact_patch_m;
    step_def.contact.contact_blend_m = def.margin_m > 0.0 ? def.margin_m : 1e-5;
    step_def.filter = impl->def.filter;
    step_def.collide_every = def.collide_every;
    st = RodContactStep::Create(*impl->linear_rod, std::move(objects), step_def, &impl->linear_step);
    if (!st.ok()) return st;
    impl->no_loads.Resize(impl->model.num_nodes);
    impl->no_loads.SetZero();
  } else {
    impl->corotational_rod = std::make_unique<CorotationalRod>();
    st = CorotationalRod::Create(impl->model, impl->corotational_rod.get());
    if (!st.ok()) return Status::Error("instrument: " + st.message());
    CorotationalContactStepDef step_def;
    step_def.collision.margin_m = def.margin_m;
    step_def.collision.method = def.collision;
    step_def.collision.force_shading = def.force_shading;
    step_def.max_contacts = def.max_contacts;
    step_def.newton_iterations = def.newton_iterations;
    step_def.refactor_every = def.refactor_every;
    step_def.collide_every = def.collide_every;
    step_def.tangential_stiffness_ratio = def.tangential_stiffness_ratio;
    step_def.contact_patch_m = def.contact_patch_m;
    step_def.filter = impl->def.filter;
    st = CorotationalContactStep::Create(*impl->corotational_rod, std::move(objects), step_def,
                                         &impl->corotational_step);
    if (!st.ok()) return st;
  }
  out->impl_ = std::move(impl);
  return Status::Ok();
}

RodContactStepOutput ToolStep::MakeOutput() const {
  if (impl_->def.model == ToolModelKind::kLinear) return impl_->linear_step.MakeOutput();
  return impl_->corotational_step.MakeOutput();
}

void ToolStep::Step(const Pose& handle, RodContactStepOutput* out) {
  Impl& m = *impl_;
  if (m.def.model == ToolModelKind::kLinear) {
    m.linear_step.Step(handle, m.no_loads, m.dt_s, out);
  } else {
    m.corotational_step.Step(handle, m.dt_s, out);
  }
  // The guard in depth: a raw force the scene cannot produce is a fault of the solve, whatever
  // its cause (the model's own guard covers residuals; this covers everything else). Zero force
  // on this tick, and a restart so the next tick does not continue from the bad state.
  if ((out->solve.flags & kContactFlagImplausible) != 0) {
    ++m.implausible;
  } else if (m.def.force_bound_n > 0.0 && !(out->solve.handle_force_n.norm() <= m.def.force_bound_n)) {
    out->solve.flags |= kContactFlagImplausible;
    out->handle_force_n.setZero();
    out->handle_moment_nm.setZero();
    ++m.implausible;
    if (m.def.model == ToolModelKind::kLinear) {
      m.linear_step.Reset();
    } else {
      m.corotational_step.RestoreLastGood();
    }
  }
  m.full_updates += out->full_update;
  ++m.ticks;
}

long ToolStep::implausible_ticks() const { return impl_->implausible; }

void ToolStep::Reset() {
  Impl& m = *impl_;
  if (m.def.model == ToolModelKind::kLinear) {
    m.linear_step.Reset();
  } else {
    m.corotational_step.Reset();
  }
  m.ticks = 0;
  m.full_updates = 0;
  m.implausible = 0;
}

void ToolStep::set_collide_every(int k) {
  Impl& m = *impl_;
  m.def.collide_every = k < 1 ? 1 : k;
  if (m.def.model == ToolModelKind::kLinear) {
    m.linear_step.set_collide_every(m.def.collide_every);
  } else {
    m.corotational_step.set_collide_every(m.def.collide_every);
  }
}

void ToolStep::set_refactor_every(int k) {
  Impl& m = *impl_;
  m.def.refactor_every = k < 1 ? 1 : k;
  if (m.def.model == ToolModelKind::kCorotational) m.corotational_step.set_refactor_every(m.def.refactor_every);
}

const RodModel& ToolStep::rod_model() const { return impl_->model; }
const ToolStepDef& ToolStep::def() const { return impl_->def; }
double ToolStep::dt_s() const { return impl_->dt_s; }
long ToolStep::ticks() const { return impl_->ticks; }
long ToolStep::full_updates() const { return impl_->full_updates; }

}  // namespace pliant::core
