#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "chronoscan/cloud/describe.hpp"
#include "chronoscan/cloud/evaluation.hpp"

namespace cc = chronoscan::cloud;

namespace {

// A latitude-longitude unit sphere, triangles counter-clockwise from outside.
cc::TriangleMesh sphere(int rings, int segments) {
  cc::TriangleMesh m;
  m.vertices.emplace_back(0, 0, 1);
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double t = M_PI * r / rings, p = 2 * M_PI * s / segments;
      m.vertices.emplace_back(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
    }
  m.vertices.emplace_back(0, 0, -1);
  const auto at = [&](int r, int s) {
    return static_cast<std::uint32_t>(1 + (r - 1) * segments + (s % segments));
  };
  const auto south = static_cast<std::uint32_t>(m.vertices.size() - 1);
  for (int s = 0; s < segments; ++s) {
    m.triangles.push_back({0, at(1, s), at(1, s + 1)});
    for (int r = 1; r + 1 < rings; ++r) {
      m.triangles.push_back({at(r, s), at(r + 1, s), at(r + 1, s + 1)});
      m.triangles.push_back({at(r, s), at(r + 1, s + 1), at(r, s + 1)});
    }
    m.triangles.push_back({at(rings - 1, s), south, at(rings - 1, s + 1)});
  }
  return m;
}

}  // namespace

TEST(ReconstructionEval, InvalidOptionsNameTheField) {
  cc::ReconstructionEvalOptions o;
  EXPECT_EQ(o.validate(), "");
  o.noise.clear();
  EXPECT_NE(o.validate().find("noise"), std::string::npos);
  o = {};
  o.samples = 0;
  EXPECT_NE(o.validate().find("samples"), std::string::npos);
  o = {};
  o.patience = 0;
  EXPECT_NE(o.validate().find("patience"), std::string::npos);
  try {
    cc::evaluate_reconstruction(sphere(8, 16), o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("patience"), std::string::npos) << e.what();
  }
  EXPECT_THROW(cc::evaluate_reconstruction(cc::TriangleMesh{}, cc::ReconstructionEvalOptions{}),
               std::invalid_argument);
}

TEST(ReconstructionEval, ANoiseFreeSphereIsReconstructedAndReported) {
  cc::ReconstructionEvalOptions o;
  o.noise = {0};
  o.samples = 4000;
  o.honeycomb = false;
  o.seed = 3;
  chronoscan::common::CollectingLog log;
  const auto rows = cc::evaluate_reconstruction(sphere(40, 80), o, &log);
  ASSERT_EQ(rows.size(), 1u);
  const auto& r = rows[0];
  EXPECT_GT(r.samples, 2000u) << "seed " << o.seed;
  EXPECT_GT(r.consistent_mst_viewpoints, 0.99) << "seed " << o.seed;
  EXPECT_LT(r.normal_error_median_deg, 5.0) << "seed " << o.seed;
  EXPECT_GT(r.mesh_triangles, 100u);
  EXPECT_LT(r.chamfer_mean, 0.01) << "seed " << o.seed;
  EXPECT_FALSE(log.lines.empty());
  const auto table = cc::format_eval_table(rows);
  EXPECT_EQ(table.rfind("noise%", 0), 0u) << table;
  EXPECT_NE(table.find("\n  0.00 "), std::string::npos) << table;
  const auto json = cc::eval_rows_json(rows);
  EXPECT_EQ(json.front(), '[');
  EXPECT_NE(json.find("\"noise_fraction_of_diagonal\": 0.0"), std::string::npos) << json;
}

TEST(DescribeCloud, CountsAttributesAndSpacing) {
  cc::PointCloud c;
  c.points = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}};
  const auto d = cc::describe_cloud("three.xyz", c);
  EXPECT_EQ(d.text.rfind("three.xyz: 3 points\n", 0), 0u) << d.text;
  EXPECT_NE(d.text.find("median 1,"), std::string::npos) << d.text;
  EXPECT_NE(d.json.find("\"points\": 3"), std::string::npos) << d.json;
}
