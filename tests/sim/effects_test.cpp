#include "sim/effects.hpp"

#include <gtest/gtest.h>

#include "sim/dof_layout.hpp"
#include "sim/errors.hpp"
#include "sim/topology.hpp"

namespace knitcal {
namespace {

TEST(Effects, ChangesAndPlainLists) {
  Effects e;
  e.apply("-sliding,+gravity");
  EXPECT_FALSE(e.sliding);
  EXPECT_FALSE(e.friction);  // friction needs sliding
  EXPECT_TRUE(e.gravity);
  e.apply("stretch,bending");
  EXPECT_EQ(e.to_string(), "stretch,bending");
  e.apply("+friction");
  EXPECT_TRUE(e.sliding);
  e.apply("none");
  EXPECT_EQ(e.to_string(), "");
  e.apply("all");
  EXPECT_EQ(e.to_string(), Effects::all().to_string());
  e.apply("-inertia");
  EXPECT_FALSE(e.damping);
}

TEST(Effects, UnknownNameIsAnError) {
  Effects e;
  try {
    e.apply("+gravity,-slidng", "--effects", "effects");
    FAIL();
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("slidng"), std::string::npos);
    EXPECT_NE(std::string(err.what()).find("--effects"), std::string::npos);
  }
  EXPECT_THROW(e.apply("stretch,-bending"), ConfigError);
  EXPECT_THROW(e.apply(""), ConfigError);
}

// One effect both on and off in one list is a contradiction, not "the last
// wins"; all/none followed by single effects is how a list is built.
TEST(Effects, AnEffectBothOnAndOffIsAnError) {
  Effects e;
  try {
    e.apply("+friction,-friction", "--effects", "effects");
    FAIL();
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("'friction' is both switched on and off"), std::string::npos) << err.what();
  }
  e.apply("-all,+stretch,+stretch");
  EXPECT_EQ(e.to_string(), "stretch");
}

TEST(DofLayout, SlidingOffAllocatesNoArcDofsAndClampsPrescribe) {
  const Topology t = build_topology(parse_pattern("garter"), 4, 4);
  Effects off = Effects::all();
  off.set("sliding", false);
  const DofLayout a(t, off);
  for (int i = 0; i < a.full_size(); ++i)
    if (i % 5 >= 3) EXPECT_FALSE(a.is_dof(i));
  DofLayout b(t, Effects::all());
  const int before = b.num_free();
  b.prescribe_nodes({0, 1, 2});
  EXPECT_EQ(b.num_dofs(), before);
  EXPECT_LT(b.num_free(), before);
  EXPECT_EQ(b.free_index(0), -1);
  EXPECT_THROW(b.prescribe(5 * 16 * 4 - 1), InputError);  // a bind-off v slot is absent
  // Free indices are dense and ordered.
  for (int k = 0; k < b.num_free(); ++k) EXPECT_EQ(b.free_index(b.free_to_full()[k]), k);
  Eigen::VectorXd c = Eigen::VectorXd::LinSpaced(b.full_size(), 0, 1);
  Eigen::VectorXd d = Eigen::VectorXd::Zero(b.full_size());
  b.scatter(b.gather(c), d);
  for (int i : b.free_to_full()) EXPECT_EQ(d[i], c[i]);
}

}  // namespace
}  // namespace knitcal
