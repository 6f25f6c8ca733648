// Peer of `seagrasp bench plan`: the same planning problems with OMPL 1.5 RRTConnect and FCL 0.7
// collision checks (link capsules against fcl::OcTree built from the same .bt map, and static
// boxes), as MoveIt would set them up. Reads problem.txt written by `seagrasp bench plan`
// (format in crates/seagrasp/src/bench_plan_cmd.rs), prints one line a run:
//   query seed ok plan_ms states_checked path_len
// or, with `check states.txt` instead of the seed count, 1/0 (valid/invalid) per state.
#include <fcl/fcl.h>
#include <octomap/octomap.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/RandomNumbers.h>
#include <ompl/util/Console.h>
#include <Eigen/Geometry>
#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Iso = Eigen::Isometry3d;

struct Row { double d, theta, a, alpha; int joint; };
struct Cap { Eigen::Vector3d a, b; double r; };

static Iso read_pose(std::istream &in) {
  double tx, ty, tz, qw, qx, qy, qz;
  in >> tx >> ty >> tz >> qw >> qx >> qy >> qz;
  Iso p = Iso::Identity();
  p.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  p.translation() = Eigen::Vector3d(tx, ty, tz);
  return p;
}

struct Problem {
  int np = 0, dof = 0;
  std::vector<Eigen::Vector3d> axes;
  std::vector<double> lower, upper;
  Iso world_from_base, base_from_arm;
  std::vector<Row> rows;
  std::vector<double> radii;
  std::vector<Cap> extra;
  std::vector<std::pair<Iso, Eigen::Vector3d>> boxes;
  double resolution = 0.02, range = 0.0, time_s = 10.0;
  int shortcut = 200;
  std::vector<std::pair<std::vector<double>, std::vector<double>>> queries;
};

static Problem read_problem(const std::string &path) {
  std::ifstream in(path);
  if (!in) { std::cerr << "cannot read " << path << "\n"; std::exit(2); }
  Problem p; std::string key; int n;
  while (in >> key) {
    if (key == "prismatic") { in >> n; for (int i = 0; i < n; ++i) { double x, y, z, lo, hi; in >> x >> y >> z >> lo >> hi; p.axes.emplace_back(x, y, z); p.lower.push_back(lo); p.upper.push_back(hi); } p.np = n; }
    else if (key == "world_from_base") p.world_from_base = read_pose(in);
    else if (key == "base_from_arm") p.base_from_arm = read_pose(in);
    else if (key == "rows") { in >> n; for (int i = 0; i < n; ++i) { Row r; in >> r.d >> r.theta >> r.a >> r.alpha >> r.joint; p.rows.push_back(r); } }
    else if (key == "joints") { in >> n; for (int i = 0; i < n; ++i) { double lo, hi; in >> lo >> hi; p.lower.push_back(lo); p.upper.push_back(hi); } }
    else if (key == "radii") { in >> n; p.radii.resize(n); for (auto &r : p.radii) in >> r; }
    else if (key == "extra") { in >> n; for (int i = 0; i < n; ++i) { Cap c; in >> c.a.x() >> c.a.y() >> c.a.z() >> c.b.x() >> c.b.y() >> c.b.z() >> c.r; p.extra.push_back(c); } }
    else if (key == "boxes") { in >> n; for (int i = 0; i < n; ++i) { Iso pose = read_pose(in); Eigen::Vector3d h; in >> h.x() >> h.y() >> h.z(); p.boxes.emplace_back(pose, h); } }
    else if (key == "resolution") in >> p.resolution;
    else if (key == "range") in >> p.range;
    else if (key == "time_s") in >> p.time_s;
    else if (key == "shortcut") in >> p.shortcut;
    else if (key == "queries") { in >> n; p.dof = (int)p.lower.size(); for (int i = 0; i < n; ++i) { std::vector<double> s(p.dof), g(p.dof); for (auto &v : s) in >> v; for (auto &v : g) in >> v; p.queries.emplace_back(s, g); } }
    else { std::cerr << "unknown key " << key << "\n"; std::exit(2); }
  }
  p.dof = (int)p.lower.size();
  return p;
}

// Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha).
static Iso dh(double d, double theta, double a, double alpha) {
  Iso t = Iso::Identity();
  t.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  t.translate(Eigen::Vector3d(0, 0, d));
  t.translate(Eigen::Vector3d(a, 0, 0));
  t.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  return t;
}

struct Checker {
  const Problem &p;
  std::vector<std::shared_ptr<fcl::CollisionObjectd>> obstacles;
  std::vector<std::shared_ptr<fcl::Capsuled>> caps;
  long checks = 0;
  Checker(const Problem &p, std::shared_ptr<const octomap::OcTree> tree) : p(p) {
    auto oc = std::make_shared<fcl::OcTreed>(tree);
    obstacles.push_back(std::make_shared<fcl::CollisionObjectd>(oc, fcl::Transform3d::Identity()));
    for (auto &b : p.boxes) {
      auto g = std::make_shared<fcl::Boxd>(2 * b.second.x(), 2 * b.second.y(), 2 * b.second.z());
      fcl::Transform3d tf(b.first.matrix());
      obstacles.push_back(std::make_shared<fcl::CollisionObjectd>(g, tf));
    }
  }
  bool capsule_free(const Eigen::Vector3d &a, const Eigen::Vector3d &b, double r) {
    Eigen::Vector3d d = b - a;
    double len = d.norm();
    fcl::Transform3d tf = fcl::Transform3d::Identity();
    if (len > 1e-12) tf.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / len).toRotationMatrix();
    tf.translation() = 0.5 * (a + b);
    std::shared_ptr<fcl::CollisionGeometryd> g;
    if (len > 1e-12) g = std::make_shared<fcl::Capsuled>(r, len); else g = std::make_shared<fcl::Sphered>(r);
    fcl::CollisionObjectd obj(g, tf);
    for (auto &o : obstacles) {
      fcl::CollisionRequestd req; fcl::CollisionResultd res;
      fcl::collide(&obj, o.get(), req, res);
      if (res.isCollision()) return false;
    }
    return true;
  }
  bool valid(const double *q) {
    ++checks;
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
    for (int i = 0; i < p.np; ++i) shift += p.axes[i] * q[i];
    Iso world_from_arm = p.world_from_base * Eigen::Translation3d(shift) * p.base_from_arm;
    Iso t = Iso::Identity();
    Eigen::Vector3d prev = world_from_arm * Eigen::Vector3d::Zero();
    for (size_t k = 0; k < p.rows.size(); ++k) {
      const Row &r = p.rows[k];
      double th = r.theta + (r.joint >= 0 ? q[p.np + r.joint] : 0.0);
      t = t * dh(r.d, th, r.a, r.alpha);
      Eigen::Vector3d cur = world_from_arm * t.translation();
      if (p.radii[k] > 0 && !capsule_free(prev, cur, p.radii[k])) return false;
      prev = cur;
    }
    for (auto &c : p.extra)
      if (!capsule_free(world_from_arm * c.a, world_from_arm * c.b, c.r)) return false;
    return true;
  }
};

int main(int argc, char **argv) {
  if (argc < 4) { std::cerr << "usage: ompl_peer problem.txt map.bt seeds\n"; return 2; }
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  Problem p = read_problem(argv[1]);
  auto tree = std::make_shared<octomap::OcTree>(0.1);
  if (!tree->readBinary(argv[2])) { std::cerr << "cannot read " << argv[2] << "\n"; return 2; }
  if (std::string(argv[3]) == "check") {
    // Validity of the states in argv[4] (one state a line): prints 1 (valid) or 0 per state.
    if (argc < 5) { std::cerr << "usage: ompl_peer problem.txt map.bt check states.txt\n"; return 2; }
    std::ifstream in(argv[4]);
    Checker checker(p, tree);
    std::vector<double> q(p.lower.size());
    while (true) {
      for (auto &v : q) in >> v;
      if (!in) break;
      std::cout << (checker.valid(q.data()) ? 1 : 0) << "\n";
    }
    return 0;
  }
  int seeds = std::atoi(argv[3]);
  auto space = std::make_shared<ob::RealVectorStateSpace>(p.dof);
  ob::RealVectorBounds bounds(p.dof);
  for (int i = 0; i < p.dof; ++i) { bounds.setLow(i, p.lower[i]); bounds.setHigh(i, p.upper[i]); }
  space->setBounds(bounds);
  for (size_t qi = 0; qi < p.queries.size(); ++qi) {
    for (int seed = 1; seed <= seeds; ++seed) {
      ompl::RNG::setSeed(seed);
      og::SimpleSetup ss(space);
      Checker checker(p, tree);
      ss.setStateValidityChecker([&](const ob::State *s) {
        return checker.valid(s->as<ob::RealVectorStateSpace::StateType>()->values);
      });
      // Same absolute edge resolution as seagrasp.
      ss.getSpaceInformation()->setStateValidityCheckingResolution(p.resolution / space->getMaximumExtent());
      auto planner = std::make_shared<og::RRTConnect>(ss.getSpaceInformation());
      if (p.range > 0) planner->setRange(p.range);
      ss.setPlanner(planner);
      ob::ScopedState<> start(space), goal(space);
      for (int i = 0; i < p.dof; ++i) { start[i] = p.queries[qi].first[i]; goal[i] = p.queries[qi].second[i]; }
      ss.setStartAndGoalStates(start, goal);
      ss.setup();
      auto t0 = std::chrono::steady_clock::now();
      ob::PlannerStatus st = ss.solve(p.time_s);
      bool ok = st == ob::PlannerStatus::EXACT_SOLUTION;
      double len = 0;
      if (ok) {
        og::PathGeometric &path = ss.getSolutionPath();
        og::PathSimplifier simp(ss.getSpaceInformation());
        simp.reduceVertices(path, p.shortcut);
        len = path.length();
      }
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      std::cout << qi << " " << seed << " " << ok << " " << ms << " " << checker.checks << " " << len << "\n";
    }
  }
  return 0;
}
