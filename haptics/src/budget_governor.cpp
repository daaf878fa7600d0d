#include "pliant/haptics/budget_governor.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace pliant::haptics {

namespace {

// The error of ValidateBudgetGovernorDef: budget governor: "field" rule (got value).
core::Status Bad(const char* field, const char* rule, double value) {
  std::string v = std::to_string(value);
  return core::Status::Error(std::string("budget governor: \"") + field + "\" " + rule + " (got " + v + ")");
}

// Per-tick factor of a max-decay envelope with this half-life (ticks).
double DecayPerTick(double half_life_ticks) {
  return half_life_ticks > 0.0 ? std::pow(0.5, 1.0 / half_life_ticks) : 0.0;
}

}  // namespace

core::Status ValidateBudgetGovernorDef(const BudgetGovernorDef& d) {
  if (!(d.budget_ns > 0.0 && std::isfinite(d.budget_ns))) return Bad("budget_ns", "must be > 0", d.budget_ns);
  if (d.num_rungs < 1 || d.num_rungs > kMaxBudgetRungs)
    return Bad("num_rungs", "must be in [1, 16]", d.num_rungs);
  for (int r = 0; r < d.num_rungs; ++r) {
    if (d.rungs[r].collide_every < 1)
      return Bad("rungs[].collide_every", "must be >= 1", d.rungs[r].collide_every);
    if (!(d.rungs[r].cost_ratio > 0.0 && d.rungs[r].cost_ratio <= 1.0))
      return Bad("rungs[].cost_ratio", "must be in (0, 1]", d.rungs[r].cost_ratio);
  }
  if (d.elements < 1) return Bad("elements", "must be >= 1", d.elements);
  if (!(d.prior_base_ns >= 0.0 && d.prior_ns_per_element >= 0.0 && d.prior_ns_per_contact >= 0.0))
    return Bad("prior_*_ns", "must be >= 0",
               std::min({d.prior_base_ns, d.prior_ns_per_element, d.prior_ns_per_contact}));
  if (!(d.prior_weight > 0.0)) return Bad("prior_weight", "must be > 0", d.prior_weight);
  if (!(d.forgetting > 0.0 && d.forgetting < 1.0))
    return Bad("forgetting", "must be in (0, 1)", d.forgetting);
  if (!(d.envelope_half_life_ticks > 0.0))
    return Bad("envelope_half_life_ticks", "must be > 0", d.envelope_half_life_ticks);
  if (!(d.contact_rise_floor >= 0.0)) return Bad("contact_rise_floor", "must be >= 0", d.contact_rise_floor);
  if (!(d.contact_rise_cap >= d.contact_rise_floor))
    return Bad("contact_rise_cap", "must be >= contact_rise_floor", d.contact_rise_cap);
  if (!(d.contact_rise_half_life_ticks > 0.0))
    return Bad("contact_rise_half_life_ticks", "must be > 0", d.contact_rise_half_life_ticks);
  if (!(d.down_fraction > 0.0 && d.down_fraction < 1.0))
    return Bad("down_fraction", "must be in (0, 1)", d.down_fraction);
  if (d.down_hold_ticks < 1) return Bad("down_hold_ticks", "must be >= 1", d.down_hold_ticks);
  if (!(d.clip_fraction >= 1.0)) return Bad("clip_fraction", "must be >= 1", d.clip_fraction);
  if (!(d.switch_margin >= 0.0 && d.switch_margin < 1.0))
    return Bad("switch_margin", "must be in [0, 1)", d.switch_margin);
  if (d.switch_hold_ticks < 0) return Bad("switch_hold_ticks", "must be >= 0", d.switch_hold_ticks);
  return core::Status::Ok();
}

BudgetGovernor::BudgetGovernor() : BudgetGovernor(BudgetGovernorDef()) {}

BudgetGovernor::BudgetGovernor(const BudgetGovernorDef& def) : def_(def) {
  def_.num_rungs = std::clamp(def_.num_rungs, 1, kMaxBudgetRungs);
  def_.elements = std::max(def_.elements, 1);
  def_.prior_weight = std::max(def_.prior_weight, 1e-9);
  def_.forgetting = std::clamp(def_.forgetting, 0.0, 1.0);
  def_.down_hold_ticks = std::max(def_.down_hold_ticks, 1);
  def_.clip_fraction = std::max(def_.clip_fraction, 1.0);
  for (BudgetRung& r : def_.rungs) {
    r.collide_every = std::max(r.collide_every, 1);
    if (!(r.cost_ratio > 0.0 && r.cost_ratio <= 1.0)) r.cost_ratio = 1.0;
  }
  def_.rungs[0].cost_ratio = 1.0;
  envelope_decay_ = DecayPerTick(def_.envelope_half_life_ticks);
  rise_decay_ = DecayPerTick(def_.contact_rise_half_life_ticks);
  Reset();
}

void BudgetGovernor::Reset() {
  // Every rung at its seed: ratio x (base + per element E) + ratio x per contact n.
  const double a0 = def_.prior_base_ns + def_.prior_ns_per_element * def_.elements;
  for (int r = 0; r < kMaxBudgetRungs; ++r) {
    Fit f;
    f.a0 = f.a = def_.rungs[r].cost_ratio * a0;
    f.b0 = f.b = def_.rungs[r].cost_ratio * def_.prior_ns_per_contact;
    fit_[r] = f;
  }
  rise_envelope_ = 0.0;
  contacts_ = 0.0;
  last_full_tick_ = -1;
  ticks_ = 0;
  hold_ = 0;
  dwell_ = 0;
  changes_ = 0;
  rung_ = 0;
  rung_ = InitialRung();
}

int BudgetGovernor::InitialRung() const {
  for (int r = 0; r < def_.num_rungs; ++r)
    if (Predict(r) <= def_.budget_ns) return r;
  return def_.num_rungs - 1;
}

void BudgetGovernor::Solve(Fit* f) const {
  // Weighted least squares of cost = m + b (n - nbar) about the weighted mean contact count nbar,
  // each parameter pulled towards the seed (a0, b0) with the weight of prior_weight observations
  // (for b: prior_weight x (1 contact)^2):
  //   b = (Snc + rb b0) / (Snn + rb),   m = (c + ra m0) / (w + ra),   a = m - b nbar,
  // Snn, Snc the centred sums, m0 = a0 + b0 nbar the seed at nbar. Centring keeps the level a pure
  // mean: with a contact count that never varies (Snn = 0) b stays at its seed and m is the mean
  // cost, instead of the seed's error being split between intercept and slope.
  const double ra = def_.prior_weight, rb = def_.prior_weight;
  const double nbar = f->w > 0.0 ? f->n / f->w : 0.0;
  const double snn = std::max(f->nn - f->n * nbar, 0.0);
  const double snc = f->nc - f->c * nbar;
  double b = (snc + rb * f->b0) / (snn + rb);
  // Cost does not fall with more contacts.
  if (!(b >= 0.0)) b = 0.0;
  const double m = (f->c + ra * (f->a0 + f->b0 * nbar)) / (f->w + ra);
  f->b = b;
  f->a = m - b * nbar;
}

void BudgetGovernor::SeedFrom(int rung) {
  // A rung run for the first time starts from what was predicted for it: the nearest run rung
  // below, scaled by the ratio of their seeds (its slope is then the seed its fit is pulled to).
  Fit& f = fit_[rung];
  for (int j = rung - 1; j >= 0; --j) {
    if (!fit_[j].observed) continue;
    const double s = def_.rungs[rung].cost_ratio / def_.rungs[j].cost_ratio;
    f.a0 = f.a = s * fit_[j].a;
    f.b0 = f.b = s * fit_[j].b;
    f.envelope.first = s * fit_[j].envelope.first;
    f.envelope.second = s * fit_[j].envelope.second;
    break;
  }
  f.observed = true;
}

void BudgetGovernor::Observe(double cost_ns, int contacts, bool full_update, int rung) {
  rung = std::clamp(rung, 0, def_.num_rungs - 1);
  // 1. The cost, clipped (a preempted or non-finite tick counts as clip_fraction x budget).
  const double clip = def_.clip_fraction * def_.budget_ns;
  const double cost = std::isnan(cost_ns) ? clip : std::clamp(cost_ns, 0.0, clip);
  const double n = static_cast<double>(std::max(contacts, 0));
  const long tick = ticks_++;
  // 2. Every envelope decays by one tick.
  for (int r = 0; r < def_.num_rungs; ++r) {
    fit_[r].envelope.Decay(envelope_decay_);
    fit_[r].intermediate.Decay(envelope_decay_);
  }
  rise_envelope_ *= rise_decay_;
  Fit& f = fit_[rung];
  if (!f.observed) SeedFrom(rung);
  if (!full_update) {
    // 3a. An intermediate tick: only its envelope.
    f.intermediate.Add(cost);
    return;
  }
  // 3b. A full tick: the contacts' rise per tick since the last full tick, ...
  if (last_full_tick_ >= 0) {
    const double rise = (n - contacts_) / static_cast<double>(tick - last_full_tick_);
    rise_envelope_ = std::max(rise_envelope_, rise);
  }
  contacts_ = n;
  last_full_tick_ = tick;
  // ... the exponentially weighted fit (a rung's first full tick replaces its seed's level: the
  // seed was a guess, this is a measurement; the seed's slope stays until contacts vary), ...
  if (f.w == 0.0) f.a0 = cost - f.b0 * n;
  const double l = def_.forgetting;
  f.w = l * f.w + 1.0;
  f.n = l * f.n + n;
  f.nn = l * f.nn + n * n;
  f.c = l * f.c + cost;
  f.nc = l * f.nc + n * cost;
  Solve(&f);
  // ... and the residual envelope. The residual is taken after the fit took this tick in: on a
  // rung's first ticks it is the cost's distance from data, not from the seed's guess; on an
  // established rung the fit moves by about (1 - forgetting) of a surprise, so the residual is
  // nearly all of it.
  f.envelope.Add(cost - (f.a + f.b * n));
}

double BudgetGovernor::PredictedContacts(int rung) const {
  rung = std::clamp(rung, 0, def_.num_rungs - 1);
  const double rise = std::clamp(rise_envelope_, def_.contact_rise_floor, def_.contact_rise_cap);
  return contacts_ + rise * def_.rungs[rung].collide_every;
}

double BudgetGovernor::FullPrediction(int rung, double contacts) const {
  const Fit& f = fit_[rung];
  if (f.observed) return f.a + f.b * contacts + f.envelope.value();
  // Never run: the nearest run rung below, scaled; none run yet: the seed.
  for (int j = rung - 1; j >= 0; --j) {
    if (fit_[j].observed)
      return def_.rungs[rung].cost_ratio / def_.rungs[j].cost_ratio * FullPrediction(j, contacts);
  }
  return f.a0 + f.b0 * contacts;
}

double BudgetGovernor::Predict(int rung) const {
  rung = std::clamp(rung, 0, def_.num_rungs - 1);
  return std::max(FullPrediction(rung, PredictedContacts(rung)), fit_[rung].intermediate.value());
}

int BudgetGovernor::Decide() {
  const double budget = def_.budget_ns;
  ++dwell_;
  const double here = Predict(rung_);
  if (here > budget && def_.num_rungs > 1) {
    // Over budget next tick: up at once to the lowest rung predicted within it ...
    int target = -1;
    for (int r = rung_ + 1; r < def_.num_rungs && target < 0; ++r)
      if (Predict(r) <= budget) target = r;
    // ... or, none being, to the rung predicted cheapest (a best effort: a higher rung's full tick
    // can cost more than a lower one's, measured in the canal), if clearly cheaper than here and
    // this rung has been given switch_hold_ticks to be measured (no wandering on noisy costs).
    if (target < 0) {
      int best = rung_;
      double best_ns = here;
      for (int r = 0; r < def_.num_rungs; ++r) {
        const double p = Predict(r);
        if (p < best_ns) {
          best = r;
          best_ns = p;
        }
      }
      if (dwell_ >= def_.switch_hold_ticks && best_ns < (1.0 - def_.switch_margin) * here) target = best;
    }
    hold_ = 0;
    if (target >= 0 && target != rung_) {
      rung_ = target;
      dwell_ = 0;
      ++changes_;
    }
  } else if (rung_ > 0 && Predict(rung_ - 1) < def_.down_fraction * budget) {
    // Well under budget one rung down: step down after down_hold_ticks such ticks in a row.
    if (++hold_ >= def_.down_hold_ticks) {
      --rung_;
      hold_ = 0;
      dwell_ = 0;
      ++changes_;
    }
  } else {
    hold_ = 0;
  }
  return rung_;
}

double BudgetGovernor::intercept_ns(int rung) const { return fit_[std::clamp(rung, 0, kMaxBudgetRungs - 1)].a; }
double BudgetGovernor::slope_ns_per_contact(int rung) const {
  return fit_[std::clamp(rung, 0, kMaxBudgetRungs - 1)].b;
}
double BudgetGovernor::envelope_ns(int rung) const {
  return fit_[std::clamp(rung, 0, kMaxBudgetRungs - 1)].envelope.value();
}
bool BudgetGovernor::observed(int rung) const {
  return fit_[std::clamp(rung, 0, kMaxBudgetRungs - 1)].observed;
}

}  // namespace pliant::haptics
