#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "chronoscan/sync/error_model.hpp"
#include "chronoscan/sync/skew_bounds.hpp"

namespace cs = chronoscan::sync;

TEST(SkewBounds, RowsAreTheErrorModelsValues) {
  cs::SkewBoundsOptions o;
  o.windows_s = {4, 64};
  o.target_skew_ppb = 50;
  const auto t = cs::skew_bounds_table(o);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].samples, 20u);
  EXPECT_EQ(t.rows[1].samples, 320u);
  EXPECT_DOUBLE_EQ(t.rows[0].min_detectable_skew,
                   cs::min_detectable_skew_error(20, 0.2, o.delay, o.confidence));
  EXPECT_DOUBLE_EQ(t.rows[1].skew_bound_752,
                   cs::maxsep_skew_error_bound(320, 0.2, o.delay, o.confidence));
  ASSERT_TRUE(t.required.has_value());
  EXPECT_GT(t.required->moon, t.required->maxsep);  // Moon needs more samples (sec. 7.5)
  // Table 8.1's first row: 136.39 PPM in the thesis, 135.75 here (docs/results.md §2).
  EXPECT_NEAR(t.rows[0].min_detectable_skew * 1e6, 135.75, 0.01);
}

TEST(SkewBounds, InvalidOptionsNameTheField) {
  const auto message = [](cs::SkewBoundsOptions o) {
    try {
      cs::skew_bounds_table(o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  cs::SkewBoundsOptions o;
  o.rate_hz = 0;
  EXPECT_NE(message(o).find("rate_hz"), std::string::npos) << message(o);
  o = {};
  o.confidence = 1;
  EXPECT_NE(message(o).find("confidence"), std::string::npos) << message(o);
  o = {};
  o.windows_s = {0.1};
  EXPECT_NE(message(o).find("fewer than 2 samples"), std::string::npos) << message(o);
  o = {};
  o.delay.shape = -1;
  EXPECT_NE(message(o).find("delay"), std::string::npos) << message(o);
}
