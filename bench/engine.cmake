# lamem-bench-engine: per-module latency (tiny checkpoint, synthetic base),
# LLaMA 12x768 prefill tokens/s at 300 tokens, measured GEMM peak.
add_executable(lamem-bench-engine engine_bench.cc)
target_link_libraries(lamem-bench-engine PRIVATE lamem_encoder lamem_reasoner lamem_action_expert CLI11::CLI11)
