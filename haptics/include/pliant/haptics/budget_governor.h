#pragma once
/// \file budget_governor.h
/// The real-time budget governor (issue 13): it picks the rung of a ladder of cheaper tick settings
/// (rung 0: the scene's own; each rung up cheaper and less accurate, scene_client.h builds it) so that
/// the NEXT tick's cost stays within a budget. Pure, deterministic (a function of the costs it was
/// given), allocation-free; the servo client feeds it and applies its choice.
///
/// Design note.
///  What. Per rung r it fits, online, the cost of a full-update tick (the collider ran: the worst tick
///  of a rung that collides every k > 1 ticks) as a model linear in the collider's contact count n:
///      cost_r(n) ~= a_r + b_r n,   seeded before any tick as ratio_r (base + per_element E + per_contact n),
///  an exponentially weighted least-squares fit about the weighted mean contact count (forgetting
///  factor per observation; level and slope each pulled towards the seed with the weight of
///  prior_weight observations, so the fit is well posed when n never varies; b_r >= 0; a rung's first
///  full tick replaces its seed's level). The element count E is fixed within a run, so a_r absorbs
///  it; it is in the seed so that a longer rod starts with a higher guess (and, when even rung 0's
///  seed is over budget, starts higher: InitialRung()). On top of the fit, an upper envelope of its
///  residuals (cost - fit, the fit having taken the tick in): a max-decay (half-life in ticks) of the
///  two largest, of which the prediction uses the second, so that one unexplained tick (a page fault,
///  a preemption) is an outlier and a second within about a half-life is not. Intermediate ticks
///  (collision skipped) keep only such an envelope of their cost. After every tick it predicts, per
///  rung,
///      P_r = max( a_r + b_r (n + rise k_r) + env_r,  intermediate_env_r ),
///  the cost of that rung's next full tick, which comes within its collision interval k_r ticks, by
///  when the contacts may have risen at `rise` per tick (a max-decay envelope of the rises per tick
///  seen between full ticks, clamped to [contact_rise_floor, contact_rise_cap]). A rung never run is
///  predicted as the nearest run rung below it scaled by their seed ratios; when first run, its fit
///  starts from that prediction. Every observed cost is first clipped to clip_fraction x budget.
///  Decide(): if P at the current rung exceeds the budget, climb at once to the lowest higher rung
///  whose P is within it (several rungs in one tick if needed). If none is, move to the rung with
///  the lowest P if that is switch_margin cheaper and the current rung has run switch_hold_ticks
///  (a best effort; the ladder is not monotone in the worst case: in the canal a full tick after 8
///  ticks without collision, with a tangent 20 iterations old, costs more than one at the scene's
///  settings), else stay: the remaining overruns are the scene's. Step down one rung only after P of
///  the rung below stayed under down_fraction x budget for down_hold_ticks consecutive ticks
///  (hysteresis: no flapping between two rungs).
///  Why. The governor of issue 4 took the worst cost of a 100-tick window and climbed one rung after
///  the window: a contact-rich burst could overrun for up to 100 ticks, and each further rung took
///  another window. A prediction from the contact count and its trend acts on the tick before the
///  cost arrives; fitting per rung learns what each rung really costs (on this machine, for this
///  scene) instead of assuming a saving per rung; the envelope makes the prediction an upper bound
///  of the recent worst rather than a mean.
///  Alternatives rejected. (1) A fixed cost table per scene and element count, measured offline:
///  wrong on any other machine or load, and as soon as the contacts differ from the bench script's.
///  (2) A high quantile (e.g. P99) of the residuals over a window: it needs a window per rung and a
///  sort or histogram per tick; two decayed maxima are O(1) and ignore exactly one outlier. (3)
///  Recursive least squares with a covariance matrix and forgetting: it winds up (the covariance
///  grows without bound) when the contact count stays constant, the common case; weighted sums with
///  a seed pull stay well posed with no excitation at all. (4) Residuals against the fit before it
///  took the tick in (the a-priori surprise): on a rung's first tick that is the seed's error, and
///  kept in the envelope it climbed the ladder on the first tick of any scene dearer than its seed.
///  (5) "None fits: go to the top rung" (the ladder's cheapest on average): measured in the canal,
///  the top rung's full ticks were the dearest, and it missed more deadlines than no governor.
///  Limits. The model is linear in contacts; a cost driven by something else (the canal's wall
///  triangles within reach of each element) reaches the prediction only through the envelope, after
///  it was seen. No rung of today's ladder makes the canal's full tick fit in half a period.

#include <array>
#include <cstdint>

#include "pliant/core/status.h"

namespace pliant::haptics {

/// Most rungs a ladder may have.
constexpr int kMaxBudgetRungs = 16;

/// One rung as the governor sees it.
struct BudgetRung {
  int collide_every = 1;    ///< ticks between full updates at this rung (its prediction horizon), >= 1.
  double cost_ratio = 1.0;  ///< seed: guessed cost relative to rung 0, (0, 1]; rung 0's is 1.
};

/// Settings of a BudgetGovernor, with documented defaults. Costs in nanoseconds.
struct BudgetGovernorDef {
  double budget_ns = 500e3;  ///< the tick's budget (ns), > 0 (the client: budget_fraction x period).
  int num_rungs = 1;         ///< rungs in `rungs`, [1, kMaxBudgetRungs].
  std::array<BudgetRung, kMaxBudgetRungs> rungs{};  ///< the ladder, rung 0 first (num_rungs used).
  int elements = 20;         ///< the rod's element count (seed of a_0), >= 1.
  /// Seed of rung 0's full-tick cost: base + per_element E + per_contact n (ns). Conservative
  /// (co-rotational, contact-rich ticks of docs/PERFORMANCE.md: about 5-30 us per element).
  double prior_base_ns = 20e3;
  double prior_ns_per_element = 8e3;
  double prior_ns_per_contact = 10e3;
  double prior_weight = 0.25;  ///< the seed's weight, in observations, > 0 (light: a guess).
  double forgetting = 0.98;   ///< per full-tick observation of a rung, (0, 1): ~50 observations.
  double envelope_half_life_ticks = 500.0;  ///< residual envelopes' half-life (ticks), > 0.
  double contact_rise_floor = 0.25;  ///< contacts per tick assumed to come at least, >= 0.
  double contact_rise_cap = 4.0;    ///< most contacts per tick assumed to come, >= floor.
  double contact_rise_half_life_ticks = 50.0;  ///< the rise envelope's half-life (ticks), > 0.
  double down_fraction = 0.5;  ///< step down when the rung below predicts under this x budget, (0, 1).
  int down_hold_ticks = 200;   ///< ... for this many consecutive ticks, >= 1.
  double clip_fraction = 2.0;  ///< an observed cost is clipped to this x budget, >= 1.
  /// No rung predicted within budget: move to the cheapest predicted only if it is at least this
  /// fraction cheaper than the current rung's prediction, [0, 1), ...
  double switch_margin = 0.1;
  /// ... and the current rung has run this many ticks since the last change, >= 0.
  int switch_hold_ticks = 500;
};

/// Checks a definition; the error names the field and the rule.
core::Status ValidateBudgetGovernorDef(const BudgetGovernorDef& def);

/// The predictive governor (design note above). Fixed size; no member allocates.
class BudgetGovernor {
 public:
  /// A governor with default settings (one rung: never moves).
  BudgetGovernor();
  /// `def` must pass ValidateBudgetGovernorDef (out-of-range values are clamped, never UB).
  explicit BudgetGovernor(const BudgetGovernorDef& def);

  /// Forgets every observation (a new run): back to the seeds, at InitialRung().
  void Reset();

  /// The rung the seed alone picks before the first tick (the lowest predicted within budget).
  int InitialRung() const;

  /// One tick: it ran at `rung` (normally rung()) with `contacts` contacts (the collider's, >= 0)
  /// and cost `cost_ns` (ns); `full_update`: the collider ran this tick.
  void Observe(double cost_ns, int contacts, bool full_update, int rung);

  /// The rung for the next tick (after Observe). Counts changes.
  int Decide();

  /// Predicted worst cost (ns) of `rung`'s next tick, from the last observed contacts (P_r above).
  double Predict(int rung) const;
  /// Contacts assumed for `rung`'s next full tick: last contacts + rise x its collision interval.
  double PredictedContacts(int rung) const;

  int rung() const { return rung_; }
  long changes() const { return changes_; }
  long ticks() const { return ticks_; }
  const BudgetGovernorDef& def() const { return def_; }
  /// The fitted model of a rung: cost ~= intercept + slope x contacts (ns, ns per contact), and its
  /// residual envelope (ns). Of a rung never run: its seed.
  double intercept_ns(int rung) const;
  double slope_ns_per_contact(int rung) const;
  double envelope_ns(int rung) const;
  bool observed(int rung) const;

 private:
  // Max-decay of the two largest values seen (both decay alike, so they keep their order); the
  // prediction uses the second, so one outlier alone does not move it.
  struct Envelope {
    double first = 0.0, second = 0.0;
    void Decay(double d) {
      first *= d;
      second *= d;
    }
    void Add(double x) {
      if (x > first) {
        second = first;
        first = x;
      } else if (x > second) {
        second = x;
      }
    }
    double value() const { return second; }
  };
  struct Fit {
    // Exponentially weighted sums of the full ticks: weight, n, n^2, cost, n cost.
    double w = 0.0, n = 0.0, nn = 0.0, c = 0.0, nc = 0.0;
    double a0 = 0.0, b0 = 0.0;  // seed (ridge target)
    double a = 0.0, b = 0.0;    // current solution
    Envelope envelope;      // full-tick residuals (ns)
    Envelope intermediate;  // intermediate-tick costs (ns)
    bool observed = false;
  };
  void Solve(Fit* f) const;
  void SeedFrom(int rung);
  double FullPrediction(int rung, double contacts) const;

  BudgetGovernorDef def_;
  std::array<Fit, kMaxBudgetRungs> fit_{};
  double envelope_decay_ = 1.0;  // per tick
  double rise_decay_ = 1.0;      // per tick
  double rise_envelope_ = 0.0;   // contacts per tick
  double contacts_ = 0.0;        // last full tick's contacts
  long last_full_tick_ = -1;     // tick index of the last full tick
  long ticks_ = 0;
  int rung_ = 0;
  int hold_ = 0;  // consecutive ticks the rung below predicted under down_fraction x budget
  long dwell_ = 0;  // ticks since the last change
  long changes_ = 0;
};

}  // namespace pliant::haptics
