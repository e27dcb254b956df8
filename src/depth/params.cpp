#include "chronoscan/depth/params.hpp"

#include <algorithm>
#include <stdexcept>

namespace chronoscan::depth {

namespace {

using common::ParamTable;

// The fields of mrf1 that follow mrf2's unless set (follow_mrf2).
constexpr const char* kFollowing[] = {"sigma_c", "eta", "sigma_l", "cg_tolerance", "anchor_weight"};

MrfOptions& mrf(DensifyParams& p, const std::string& section) {
  return section == "mrf1" ? p.mrf1 : p.mrf2;
}

double& mrf_field(MrfOptions& o, const std::string& name) {
  if (name == "sigma_c") return o.sigma_c;
  if (name == "eta") return o.eta;
  if (name == "sigma_l") return o.sigma_l;
  if (name == "cg_tolerance") return o.cg_tolerance;
  return o.anchor_weight;
}

const ParamInfo* find_param(const std::string& section, const std::string& name) {
  for (const auto& i : param_table())
    if (i.section == section && i.name == name) return &i;
  return nullptr;
}

}  // namespace

// clang-format off
const std::vector<ParamInfo>& param_table() {
  using P = DensifyParams;
  static const std::vector<ParamInfo> t{
      {"mrf2", "lambda_data", "--lambda-data", "mrf2: data weight l_dat (eq. 5.8)",
       [](P& p) -> double& { return p.mrf2.lambda_data; }, true},
      {"mrf2", "lambda_1st", "--lambda-1st", "mrf2: first-order weight (eq. 5.9)",
       [](P& p) -> double& { return p.mrf2.lambda_1st; }, true},
      {"mrf2", "lambda_2nd", "--lambda-2nd", "mrf2: second-order weight (eq. 5.13)",
       [](P& p) -> double& { return p.mrf2.lambda_2nd; }, true},
      {"mrf2", "sigma_c", "--sigma-c",
       "mrf2 (and mrf1 unless --mrf1-sigma-c): colour scale (eq. 5.10), grey levels of a "
       "0-255 image",
       [](P& p) -> double& { return p.mrf2.sigma_c; }, true},
      {"mrf1", "lambda_data", "--mrf1-lambda-data", "mrf1: data weight",
       [](P& p) -> double& { return p.mrf1.lambda_data; }, true},
      {"mrf1", "lambda_1st", "--mrf1-lambda-1st", "mrf1: first-order weight",
       [](P& p) -> double& { return p.mrf1.lambda_1st; }, true},
      {"mrf2", "eta", "--eta",
       "mrf2 (and mrf1): laser sensor model (eq. 5.44): down-weighting at edges, 0 = off",
       [](P& p) -> double& { return p.mrf2.eta; }, true},
      {"mrf2", "sigma_l", "--sigma-l", "mrf2 (and mrf1): laser sensor model: radius, pixels",
       [](P& p) -> double& { return p.mrf2.sigma_l; }, true},
      {"nrc", "sigma_d", "--nrc-sigma-d", "nrc: distance scale, node spacings (eq. 5.2)",
       [](P& p) -> double& { return p.nrc.sigma_d; }, true},
      {"nrc", "sigma_c", "--nrc-sigma-c", "nrc: colour scale, colour std devs (eq. 5.2)",
       [](P& p) -> double& { return p.nrc.sigma_c; }, true},
      {"lic", "sigma_c", "--lic-sigma-c", "lic: colour scale, colour std devs (eq. 5.5)",
       [](P& p) -> double& { return p.lic.sigma_c; }, true},
      {"plic", "min_sigma_c", "--plic-min-sigma-c",
       "plic: floor on eq. 5.7's sigma_c, grey levels of a 0-255 image",
       [](P& p) -> double& { return p.plic.min_sigma_c; }, false},
      {"mrf2", "anchor_weight", "--anchor",
       "mrf (both): pull towards the nearest measurement, fraction of lambda_data",
       [](P& p) -> double& { return p.mrf2.anchor_weight; }, false},
      {"mrf2", "cg_tolerance", "--cg-tolerance", "mrf (both): relative residual to stop CG at",
       [](P& p) -> double& { return p.mrf2.cg_tolerance; }, false},
      {"mrf1", "sigma_c", "--mrf1-sigma-c",
       "mrf1: colour scale, grey levels of a 0-255 image (default: follows --sigma-c)",
       [](P& p) -> double& { return p.mrf1.sigma_c; }, true},
      {"mrf1", "eta", nullptr, "mrf1: laser sensor model (default: follows mrf2's)",
       [](P& p) -> double& { return p.mrf1.eta; }, true},
      {"mrf1", "sigma_l", nullptr, "mrf1: sensor model radius, pixels (default: follows mrf2's)",
       [](P& p) -> double& { return p.mrf1.sigma_l; }, true},
  };
  return t;
}
// clang-format on

std::vector<const ParamInfo*> method_param_infos(const std::string& method) {
  std::vector<const ParamInfo*> out;
  for (const auto& i : param_table())
    if (i.in_file && i.section == method) out.push_back(&i);
  std::sort(out.begin(), out.end(),
            [](const ParamInfo* a, const ParamInfo* b) { return std::string(a->name) < b->name; });
  return out;
}

void set_param(DensifyParams& p, const std::string& method, const std::string& name, double value) {
  const ParamInfo* i = find_param(method, name);
  if (i == nullptr || !i->in_file) {
    std::string known;
    for (const auto* k : method_param_infos(method))
      known += (known.empty() ? "" : ", ") + std::string(k->name);
    throw std::invalid_argument("method '" + method + "' has no parameter '" + name + "'" +
                                (known.empty() ? " (it has none)" : " (it has " + known + ")"));
  }
  i->field(p) = value;
}

std::map<std::string, double> method_params(const DensifyParams& p, const std::string& method) {
  DensifyParams q = p;
  std::map<std::string, double> out;
  for (const auto* i : method_param_infos(method)) out[i->name] = i->field(q);
  return out;
}

const std::vector<std::string>& peer_names() {
  static const std::vector<std::string> n{"cv-guided", "cv-jbf", "cv-fgs", "cv-fbs"};
  return n;
}

bool is_peer(const std::string& name) {
  return std::find(peer_names().begin(), peer_names().end(), name) != peer_names().end();
}

std::string solver_name(MrfSolver s) {
  switch (s) {
    case MrfSolver::kAuto:
      return "auto";
    case MrfSolver::kCholesky:
      return "cholesky";
    case MrfSolver::kCg:
      return "cg";
    case MrfSolver::kMgCg:
      return "mg-cg";
    case MrfSolver::kMultigrid:
      return "mg";
  }
  return "?";
}

MrfSolver parse_solver(const std::string& name) {
  for (auto s : {MrfSolver::kAuto, MrfSolver::kCholesky, MrfSolver::kCg, MrfSolver::kMgCg,
                 MrfSolver::kMultigrid})
    if (solver_name(s) == name) return s;
  throw std::invalid_argument("solver must be auto, cholesky, cg, mg-cg or mg, not '" + name + "'");
}

void follow_mrf2(DensifyParams& p,
                 const std::function<int(const std::string&, const std::string&)>& level) {
  for (const char* name : kFollowing) {
    const int own = level("mrf1", name);
    if (own == 0 || own < level("mrf2", name))
      mrf_field(mrf(p, "mrf1"), name) = mrf_field(mrf(p, "mrf2"), name);
  }
  p.mrf1.solver = p.mrf2.solver;
}

void apply_params(DensifyParams& p, const ParamTable& table, const std::string& file,
                  const IsGiven& is_flag_given, ParamTable* peers) {
  const auto given = [&](const std::string& s, const std::string& n) {
    return is_flag_given && is_flag_given(s, n);
  };
  for (const auto& [m, ps] : table) {
    if (is_peer(m)) {
      if (peers) (*peers)[m] = ps;
      continue;
    }
    if (!parse_method(m)) throw std::invalid_argument(file + ": unknown method '" + m + "'");
    for (const auto& [k, v] : ps) {
      DensifyParams probe;
      try {
        set_param(given(m, k) ? probe : p, m, k, v);  // a given flag wins over the file
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(file + ": " + e.what());
      }
    }
  }
  follow_mrf2(p, [&](const std::string& s, const std::string& n) {
    if (given(s, n)) return 2;
    const auto it = table.find(s);
    return it != table.end() && it->second.count(n) ? 1 : 0;
  });
  if (auto m = p.validate(); !m.empty()) throw std::invalid_argument(m);
}

}  // namespace chronoscan::depth
