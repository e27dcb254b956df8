// The one parameter rule: defaults < parameter file < flags, and mrf1 follows mrf2 unless set.
#include <gtest/gtest.h>

#include <stdexcept>

#include "chronoscan/depth/params.hpp"

namespace cd = chronoscan::depth;

TEST(DepthParams, FileThenFlagsAndMrf1FollowsMrf2UnlessSet) {
  cd::DensifyParams p;
  p.mrf2.lambda_2nd = 7;  // as if --lambda-2nd 7 had been given
  const auto given = [](const std::string& s, const std::string& n) {
    return s == "mrf2" && n == "lambda_2nd";
  };
  const chronoscan::common::ParamTable file{{"mrf2", {{"lambda_2nd", 1}, {"sigma_c", 10}}},
                                            {"mrf1", {{"eta", 0.5}}},
                                            {"cv-fgs", {{"lambda", 30}}}};
  chronoscan::common::ParamTable peers;
  cd::apply_params(p, file, "f.json", given, &peers);
  EXPECT_EQ(p.mrf2.lambda_2nd, 7);  // the flag wins over the file
  EXPECT_EQ(p.mrf2.sigma_c, 10);
  EXPECT_EQ(p.mrf1.sigma_c, 10);  // follows mrf2's file value
  EXPECT_EQ(p.mrf1.eta, 0.5);     // a hand-written mrf1.eta is kept
  EXPECT_EQ(p.mrf2.eta, 0);
  EXPECT_EQ(peers.at("cv-fgs").at("lambda"), 30);
  EXPECT_EQ(cd::method_params(p, "mrf1").at("eta"), 0.5);
}

TEST(DepthParams, FlagOnMrf2BeatsFileOnMrf1) {
  cd::DensifyParams p;
  p.mrf2.sigma_c = 3;  // --sigma-c 3
  cd::apply_params(
      p, {{"mrf1", {{"sigma_c", 10}}}}, "f.json",
      [](const std::string& s, const std::string& n) { return s == "mrf2" && n == "sigma_c"; });
  EXPECT_EQ(p.mrf1.sigma_c, 3);
}

TEST(DepthParams, UnknownNamesAndBadValuesAreRefused) {
  cd::DensifyParams p;
  EXPECT_THROW(cd::apply_params(p, {{"mrf9", {{"sigma_c", 1}}}}, "f.json"), std::invalid_argument);
  EXPECT_THROW(cd::apply_params(p, {{"mrf2", {{"lambda_3rd", 1}}}}, "f.json"),
               std::invalid_argument);
  EXPECT_THROW(cd::apply_params(p, {{"mrf2", {{"lambda_data", 0}}}}, "f.json"),
               std::invalid_argument);
  EXPECT_THROW(cd::parse_solver("magic"), std::invalid_argument);
  EXPECT_EQ(cd::parse_solver(cd::solver_name(cd::MrfSolver::kMgCg)), cd::MrfSolver::kMgCg);
}
