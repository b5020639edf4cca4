// closerange_bench: the C++ micro-benchmarks of each stage, one after another.
// `closerange bench` (Python) measures the whole fused frame; these isolate the stages.
// Usage: closerange_bench [stage ...]   (no argument: all)
#include <cstring>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

void bench_render();
void bench_self_filter();
void bench_dist();
void bench_reach();
void bench_reach_once();
void bench_classify();
void bench_sets();
void bench_prepare();
void bench_bits();
void bench_camera();

int main(int argc, char** argv) {
  const std::vector<std::pair<std::string, void (*)()>> stages = {
      {"render", bench_render},     {"selffilter", bench_self_filter},
      {"reach", bench_reach},       {"reach-once", bench_reach_once},
      {"classify", bench_classify}, {"sets", bench_sets},
      {"prepare", bench_prepare},   {"bits", bench_bits},
      {"camera", bench_camera},     {"dist", bench_dist}};
  for (const auto& [name, run] : stages) {
    bool wanted = argc < 2 && name != "reach-once";  // (one C(t) for callgrind: only when named)
    for (int i = 1; i < argc; ++i) wanted = wanted || name == argv[i];
    if (!wanted) continue;
    std::cout << "== " << name << "\n";
    run();
  }
  return 0;
}
