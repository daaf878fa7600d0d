// The predictive budget governor (budget_governor.h) on synthetic cost sequences: it climbs on the
// tick its prediction crosses the budget, before the costs do; it holds under budget and under noise;
// it steps down with hysteresis; a one-rung ladder never moves; it allocates nothing. Decisions are
// asserted, never wall time.

#include "pliant/haptics/budget_governor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "allocation_count.h"

namespace pliant::haptics {
namespace {

constexpr double kBudgetNs = 500e3;   // half of a 1 ms period
constexpr double kPeriodNs = 1000e3;

// Four rungs colliding every 1, 2, 4, 8 ticks, each seeded at half the cost of the one below.
BudgetGovernorDef Ladder4() {
  BudgetGovernorDef d;
  d.budget_ns = kBudgetNs;
  d.num_rungs = 4;
  for (int r = 0; r < 4; ++r) {
    d.rungs[r].collide_every = 1 << r;
    d.rungs[r].cost_ratio = std::pow(0.5, r);
  }
  return d;
}

// A synthetic tool on that ladder: a full tick at rung r costs (10 us + 20 us per contact) / 2^r,
// an intermediate tick 5 us; rung r collides every 2^r ticks (the core's rule: rod_contact_step.cpp).
struct SyntheticTool {
  int since = 0;
  double base_ns = 10e3, per_contact_ns = 20e3, intermediate_ns = 5e3;
  bool Full(int collide_every) {
    const bool full = since == 0 || since >= collide_every;
    since = full ? 1 : since + 1;
    return full;
  }
  double Cost(int rung, int contacts, bool full) const {
    return full ? (base_ns + per_contact_ns * contacts) * std::pow(0.5, rung) : intermediate_ns;
  }
};

// One tick's record.
struct Tick {
  int rung = 0;        // rung the tick ran at
  int next = 0;        // the governor's decision after it
  double cost = 0.0;   // observed cost
  double predicted = 0.0;  // prediction for `rung` after observing the tick (what Decide used)
  bool full = true;
};

// Runs the synthetic tool for the contact sequence `contacts` (one entry per tick).
std::vector<Tick> Drive(BudgetGovernor* g, SyntheticTool* tool, const std::vector<int>& contacts) {
  std::vector<Tick> ticks;
  for (int n : contacts) {
    Tick t;
    t.rung = g->rung();
    t.full = tool->Full(g->def().rungs[t.rung].collide_every);
    t.cost = tool->Cost(t.rung, n, t.full);
    g->Observe(t.cost, n, t.full, t.rung);
    t.predicted = g->Predict(t.rung);
    t.next = g->Decide();
    ticks.push_back(t);
  }
  return ticks;
}

// The rule, checked on every tick: up iff the prediction for the current rung is over budget (and a
// rung is left); down by exactly one rung.
void ExpectTheRule(const std::vector<Tick>& ticks, int num_rungs) {
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    const Tick& t = ticks[i];
    if (t.rung + 1 < num_rungs) {
      EXPECT_EQ(t.next > t.rung, t.predicted > kBudgetNs) << "tick " << i;
    }
    if (t.next < t.rung) {
      EXPECT_EQ(t.next, t.rung - 1) << "tick " << i;
    }
  }
}

std::vector<int> Repeat(int n, int ticks) { return std::vector<int>(static_cast<std::size_t>(ticks), n); }

std::vector<int> Concat(std::vector<int> a, const std::vector<int>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(BudgetGovernor, ClimbsBeforeARisingContactCountMakesATickOverrun) {
  // Contacts rise 0 -> 30 at 2 per tick (10 us + 20 us/contact reaches the 500 us budget at 24.5
  // contacts): the governor climbs on the tick its prediction (contacts + trend, fitted model,
  // residual envelope) crosses the budget, while every observed tick is still within it.
  BudgetGovernor g(Ladder4());
  SyntheticTool tool;
  std::vector<int> contacts = Repeat(0, 1000);
  for (int n = 2; n <= 30; n += 2) contacts.push_back(n);
  contacts = Concat(contacts, Repeat(30, 2000));
  const std::vector<Tick> ticks = Drive(&g, &tool, contacts);
  ExpectTheRule(ticks, 4);
  int first_climb = -1;
  double worst = 0.0;
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    worst = std::max(worst, ticks[i].cost);
    if (first_climb < 0 && ticks[i].next > ticks[i].rung) first_climb = static_cast<int>(i);
  }
  ASSERT_GE(first_climb, 1000) << "no climb in free air";
  EXPECT_LT(contacts[first_climb], 25) << "the prediction crossed before the cost did";
  EXPECT_LE(ticks[first_climb].cost, kBudgetNs);
  EXPECT_LE(worst, kBudgetNs) << "no tick ever exceeded the budget";
  EXPECT_GE(g.rung(), 1);
  EXPECT_LE(g.changes(), 2) << "one climb (perhaps two), no flapping at 30 contacts";
}

TEST(BudgetGovernor, ClimbsOnTheTickOfAContactStepAndStepsDownWithHysteresis) {
  // A step 0 -> 30 contacts in one tick cannot be foreseen: that tick costs 610 us (over the
  // budget, under the period); the governor climbs on that same tick, several rungs at once if
  // needed, and no later tick exceeds the budget. While the 30 contacts stay, the rung below is
  // over budget: it holds. When they vanish it steps down one rung at a time, each after at least
  // down_hold_ticks ticks under half the budget, back to the scene's settings.
  const BudgetGovernorDef def = Ladder4();
  BudgetGovernor g(def);
  SyntheticTool tool;
  const int step = 500, vanish = 3500;
  const std::vector<int> contacts = Concat(Concat(Repeat(0, step), Repeat(30, vanish - step)), Repeat(0, 6000));
  const std::vector<Tick> ticks = Drive(&g, &tool, contacts);
  ExpectTheRule(ticks, 4);
  EXPECT_EQ(ticks[step].rung, 0);
  EXPECT_GT(ticks[step].cost, kBudgetNs);
  EXPECT_LT(ticks[step].cost, kPeriodNs);
  EXPECT_GT(ticks[step].next, 0) << "climbs on the step's own tick";
  int last_down = vanish - 1;  // the last tick with contacts
  int downs = 0, ups = 0;
  for (int i = 0; i < static_cast<int>(ticks.size()); ++i) {
    const Tick& t = ticks[i];
    if (i < step) {
      EXPECT_EQ(t.next, 0) << "tick " << i;
    }
    if (i > step) {
      EXPECT_LE(t.cost, kBudgetNs) << "tick " << i;
    }
    if (t.next > t.rung) ++ups;
    if (t.next < t.rung) {
      ++downs;
      EXPECT_GE(i, vanish) << "no step down while the contacts stay";
      EXPECT_GE(i - last_down, def.down_hold_ticks) << "tick " << i;
      last_down = i;
    }
  }
  EXPECT_EQ(ups, 1);
  EXPECT_EQ(downs, ticks[step].next) << "down one rung at a time";
  EXPECT_EQ(g.rung(), 0) << "back at the scene's settings";
  EXPECT_EQ(g.changes(), ups + downs);
}

TEST(BudgetGovernor, SteadyCostsFarUnderBudgetChangeNothing) {
  BudgetGovernor g(Ladder4());
  for (int i = 0; i < 20000; ++i) {
    g.Observe(50e3 + (i % 7) * 1e3, 1 + i % 2, true, g.rung());
    EXPECT_EQ(g.Decide(), 0);
  }
  EXPECT_EQ(g.changes(), 0);
  EXPECT_LT(g.Predict(0), kBudgetNs * 0.25);
}

TEST(BudgetGovernor, NoiseAtEightyPercentOfBudgetWithRareSpikesDoesNotFlap) {
  // Every tick costs 80 % of the budget (x 2^-rung) +- 5 % uniform noise, one tick in 997 is a 30 %
  // spike (over the budget at rung 0). Noise alone never climbs; a spike may climb once; the rung
  // below then stays at 80 %, over half the budget, so it never steps back: a bounded number of
  // changes in a minute of ticks, however many spikes. (With spikes ~1 s apart each is an outlier
  // to the envelope, so in fact none climbs.)
  BudgetGovernor g(Ladder4());
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> noise(-0.05, 0.05);
  int first_spike_seen = -1;
  for (int i = 0; i < 60000; ++i) {
    const int rung = g.rung();
    const bool spike = i % 997 == 996;
    const double cost = 0.8 * kBudgetNs * std::pow(0.5, rung) * (1.0 + noise(rng)) * (spike ? 1.3 : 1.0);
    g.Observe(cost, 5, true, rung);
    g.Decide();
    if (spike && first_spike_seen < 0) first_spike_seen = i;
    if (first_spike_seen < 0) {
      ASSERT_EQ(g.changes(), 0) << "noise alone at tick " << i;
    }
  }
  EXPECT_LE(g.changes(), 2);
  EXPECT_EQ(g.changes(), 0) << "one 30 % spike a second is each time an outlier (the robust envelope)";
}

TEST(BudgetGovernor, OneUnexplainedSpikeIsAnOutlierASecondIsNot) {
  // Ticks of 50 us with one contact; one tick costs 1 ms (a page fault, a preemption the CPU clock
  // did not exclude): the envelope the prediction uses is the second largest residual, so that
  // tick alone moves nothing. A second one within the envelope's memory (here 100 ticks later)
  // climbs; the rung below then steps back down after the hold once the spikes decayed.
  const BudgetGovernorDef def = Ladder4();
  BudgetGovernor g(def);
  for (int i = 0; i < 3000; ++i) {
    g.Observe(i == 1000 ? 1e6 : 50e3, 1, true, 0);
    ASSERT_EQ(g.Decide(), 0) << "tick " << i;
  }
  for (int i = 0; i < 100; ++i) {
    g.Observe(i == 0 || i == 99 ? 1e6 : 50e3, 1, true, 0);
    g.Decide();
  }
  EXPECT_GT(g.rung(), 0) << "two spikes within 100 ticks";
  EXPECT_EQ(g.changes(), 1);
  for (int i = 0; i < 10000 && g.rung() > 0; ++i) {
    const int rung = g.rung();
    g.Observe(50e3 * std::pow(0.5, rung), 1, true, rung);
    g.Decide();
  }
  EXPECT_EQ(g.rung(), 0);
}

TEST(BudgetGovernor, WhenNoRungFitsItSettlesOnTheCheapestMeasuredRung) {
  // Every rung's full tick is over the budget and the ladder is not monotone (measured in the
  // canal: colliding every 8 ticks with a stale tangent made the full tick dearer than colliding
  // every tick): 700, 665, 770, 840 us. The governor tries rungs its seeds promise cheaper, learns
  // each, and settles on the cheapest measured (rung 1); it does not keep wandering.
  BudgetGovernorDef def = Ladder4();
  for (int r = 0; r < 4; ++r) def.rungs[r].collide_every = 1;
  BudgetGovernor g(def);
  const double cost[] = {700e3, 665e3, 770e3, 840e3};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(-0.02, 0.02);
  long changes_at_half = 0;
  for (int i = 0; i < 20000; ++i) {
    const int rung = g.rung();
    g.Observe(cost[rung] * (1.0 + noise(rng)), 3, true, rung);
    g.Decide();
    if (i == 9999) changes_at_half = g.changes();
  }
  EXPECT_EQ(g.rung(), 1);
  EXPECT_LE(g.changes(), 6);
  EXPECT_EQ(g.changes(), changes_at_half) << "settled: no change in the second half";
  for (int r = 0; r < 4; ++r) EXPECT_TRUE(g.observed(r)) << "rung " << r << " was tried";
}

TEST(BudgetGovernor, OneRungLadderNeverMoves) {
  BudgetGovernorDef def = Ladder4();
  def.num_rungs = 1;
  BudgetGovernor g(def);
  EXPECT_EQ(g.InitialRung(), 0);
  for (int i = 0; i < 1000; ++i) {
    g.Observe(10 * kBudgetNs, 200, i % 2 == 0, 0);
    EXPECT_EQ(g.Decide(), 0);
  }
  EXPECT_GT(g.Predict(0), kBudgetNs);
  EXPECT_EQ(g.changes(), 0);
}

TEST(BudgetGovernor, ObserveDecideAndPredictAllocateNothing) {
  BudgetGovernor g(Ladder4());
  SyntheticTool tool;
  double sink = 0.0;
  const long n = test::CountAllocations([&] {
    for (int i = 0; i < 10000; ++i) {
      const int rung = g.rung();
      const int contacts = (i / 100) % 40;
      const bool full = tool.Full(g.def().rungs[rung].collide_every);
      g.Observe(tool.Cost(rung, contacts, full), contacts, full, rung);
      sink += g.Predict(rung) + g.PredictedContacts(rung);
      g.Decide();
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_GT(g.changes(), 0) << "the sequence did move the governor";
  EXPECT_GT(sink, 0.0);
}

TEST(BudgetGovernor, PredictionIsAnUpperBoundOfTheNextTick) {
  // Costs 50 us + 30 us per contact, +- 10 % noise, contacts a random walk of +-1 per tick in
  // [0, 8]: the tick after each prediction costs more than predicted on under 2 % of the ticks (a
  // mean would be exceeded on about half).
  BudgetGovernorDef def = Ladder4();
  def.num_rungs = 1;
  BudgetGovernor g(def);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-0.1, 0.1);
  std::uniform_int_distribution<int> walk(-1, 1);
  int n = 4, exceeded = 0, counted = 0;
  double predicted = 0.0;
  for (int i = 0; i < 20000; ++i) {
    n = std::clamp(n + walk(rng), 0, 8);
    const double cost = (50e3 + 30e3 * n) * (1.0 + noise(rng));
    if (i >= 500) {
      ++counted;
      exceeded += cost > predicted;
    }
    g.Observe(cost, n, true, 0);
    predicted = g.Predict(0);
    g.Decide();
  }
  EXPECT_LT(exceeded, counted / 50);
  // The fit itself finds the slope (30 us per contact) within 15 %.
  EXPECT_NEAR(g.slope_ns_per_contact(0), 30e3, 4.5e3);
}

TEST(BudgetGovernor, SeedsFromTheElementCountAndScalesRungsNeverRun) {
  // Before any tick: rung 0's seed is base + per_element x elements (+ per_contact x contacts).
  BudgetGovernorDef def = Ladder4();
  def.elements = 20;
  BudgetGovernor g(def);
  EXPECT_DOUBLE_EQ(g.intercept_ns(0), def.prior_base_ns + 20 * def.prior_ns_per_element);
  EXPECT_EQ(g.InitialRung(), 0);
  EXPECT_EQ(g.rung(), 0);
  // A rod of 100 elements: 820 us is over the budget, its half (rung 1) within it: it starts there.
  def.elements = 100;
  BudgetGovernor long_rod(def);
  EXPECT_EQ(long_rod.InitialRung(), 1);
  EXPECT_EQ(long_rod.rung(), 1);
  EXPECT_EQ(long_rod.changes(), 0) << "the start is not a change";
  // After ticks at rung 0, a rung never run is predicted as rung 0's fit scaled by its seed ratio.
  for (int i = 0; i < 100; ++i) g.Observe(40e3 + 5e3 * (i % 3), 2, true, 0);
  EXPECT_TRUE(g.observed(0));
  EXPECT_FALSE(g.observed(2));
  const double n2 = g.PredictedContacts(2);
  EXPECT_EQ(n2, 2 + def.contact_rise_floor * 4) << "steady contacts: the floor's rise over 4 ticks";
  EXPECT_NEAR(g.Predict(2), 0.25 * (g.intercept_ns(0) + g.slope_ns_per_contact(0) * n2 + g.envelope_ns(0)),
              1e-6);
  // Reset forgets the fits.
  g.Reset();
  EXPECT_FALSE(g.observed(0));
  EXPECT_EQ(g.ticks(), 0);
}

TEST(BudgetGovernor, BadSettingsAreNamed) {
  BudgetGovernorDef def = Ladder4();
  EXPECT_TRUE(ValidateBudgetGovernorDef(def).ok());
  def.num_rungs = 0;
  EXPECT_NE(ValidateBudgetGovernorDef(def).message().find("num_rungs"), std::string::npos);
  def = Ladder4();
  def.rungs[2].cost_ratio = 1.5;
  EXPECT_NE(ValidateBudgetGovernorDef(def).message().find("cost_ratio"), std::string::npos);
  def = Ladder4();
  def.forgetting = 1.0;
  EXPECT_NE(ValidateBudgetGovernorDef(def).message().find("forgetting"), std::string::npos);
  def = Ladder4();
  def.down_fraction = 1.0;
  EXPECT_NE(ValidateBudgetGovernorDef(def).message().find("down_fraction"), std::string::npos);
  def = Ladder4();
  def.switch_margin = -0.1;
  EXPECT_NE(ValidateBudgetGovernorDef(def).message().find("switch_margin"), std::string::npos);
}

}  // namespace
}  // namespace pliant::haptics
