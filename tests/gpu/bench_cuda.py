"""CUDA benchmark cases for docs/performance.md (run on the GPU machine)."""
import json

from warp_ep.bench import bench_case

for model, batch in (("humanoid", 8192), ("humanoid", 32768), ("humanoid-walk", 8192),
                     ("humanoid-walk", 32768), ("arm3", 32768)):
    print(json.dumps(bench_case(model, batch, 1000, device="cuda", repeats=3)), flush=True)
print(json.dumps(bench_case("humanoid", 4096, 300, device="cpu", repeats=2)), flush=True)
