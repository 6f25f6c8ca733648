// OctoMap side of seagrasp's mapping peer benchmark (bench/octomap/run.sh).
//
// Reads a scan graph written by `seagrasp bench map` (points in the map frame, the pose
// translation is the sensor origin, as graph2tree -g), inserts every scan into a fresh
// octomap::OcTree with insertPointCloud(scan, origin, maxrange = -1, lazy_eval = false,
// discretize = false) `repeats` times, and prints one JSON line:
//   {"resolution_m":..,"seconds":[..],"cpu_seconds":[..],"nodes":..,"leaves":..,"memory_bytes":..}
// (wall-clock and process CPU time of each run)
// The tree of the last run is written as a .bt file for the agreement check.
//
// usage: octomap_insert SCANS.graph RESOLUTION_M REPEATS OUT.bt
#include <octomap/octomap.h>

#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s SCANS.graph RESOLUTION_M REPEATS OUT.bt\n", argv[0]);
    return 2;
  }
  const double res = std::atof(argv[2]);
  const int repeats = std::atoi(argv[3]);
  if (!(res > 0.0) || repeats < 1) {
    std::fprintf(stderr, "bad resolution %s or repeats %s\n", argv[2], argv[3]);
    return 2;
  }
  octomap::ScanGraph graph;
  if (!graph.readBinary(argv[1]) || graph.size() == 0) {
    std::fprintf(stderr, "cannot read scans from %s\n", argv[1]);
    return 1;
  }
  std::vector<double> seconds, cpu_seconds;
  octomap::OcTree* tree = nullptr;
  for (int r = 0; r < repeats; ++r) {
    delete tree;
    tree = new octomap::OcTree(res);
    auto t0 = std::chrono::steady_clock::now();
    std::clock_t c0 = std::clock();
    for (octomap::ScanGraph::iterator it = graph.begin(); it != graph.end(); ++it) {
      tree->insertPointCloud(*(*it)->scan, (*it)->pose.trans(), -1.0, false, false);
    }
    std::clock_t c1 = std::clock();
    auto t1 = std::chrono::steady_clock::now();
    seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
    cpu_seconds.push_back(double(c1 - c0) / CLOCKS_PER_SEC);
  }
  std::printf("{\"resolution_m\":%.17g,\"seconds\":[", res);
  for (size_t i = 0; i < seconds.size(); ++i) std::printf("%s%.9f", i ? "," : "", seconds[i]);
  std::printf("],\"cpu_seconds\":[");
  for (size_t i = 0; i < cpu_seconds.size(); ++i) std::printf("%s%.9f", i ? "," : "", cpu_seconds[i]);
  std::printf("],\"nodes\":%zu,\"leaves\":%zu,\"memory_bytes\":%zu}\n", tree->size(),
              tree->getNumLeafNodes(), tree->memoryUsage());
  if (!tree->writeBinary(argv[4])) {
    std::fprintf(stderr, "cannot write %s\n", argv[4]);
    return 1;
  }
  delete tree;
  return 0;
}
