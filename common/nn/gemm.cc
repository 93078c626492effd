#include "common/nn/gemm.h"

#include <map>
#include <vector>

#include <Eigen/Core>

#include <omp.h>

#ifdef LAMEM_HAVE_DNNL
#include <oneapi/dnnl/dnnl.hpp>
#endif

namespace lamem::nn {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

#ifdef LAMEM_HAVE_DNNL
namespace {
dnnl::engine& Engine() {
  static dnnl::engine eng(dnnl::engine::kind::cpu, 0);
  return eng;
}
dnnl::stream& Stream() {
  thread_local dnnl::stream s(Engine());
  return s;
}
}  // namespace

namespace {
// Below this many multiply-adds a GEMM runs on the calling thread only: a
// parallel region costs more than it saves there, and much more when the
// cores are shared (spinning or sleeping barriers).
constexpr long long kSerialMacs = 1LL << 23;

// Sets the calling thread's OpenMP team size for the scope (oneDNN sizes its
// parallel work by omp_get_max_threads() when a primitive is created and run).
class ScopedThreads {
 public:
  explicit ScopedThreads(bool serial) : saved_(omp_get_max_threads()), active_(serial && saved_ > 1) {
    if (active_) omp_set_num_threads(1);
  }
  ~ScopedThreads() {
    if (active_) omp_set_num_threads(saved_);
  }

 private:
  int saved_;
  bool active_;
};
}  // namespace

struct DenseWeight::Impl {
  struct Packed {
    dnnl::memory::desc md;
    dnnl::memory mem;
  };
  struct Prim {
    dnnl::matmul mm;
    dnnl::memory src, dst, bias;
    dnnl::memory user_src;  // bf16 only: the caller's f32 activations
    dnnl::reorder to_bf16;  // bf16 only: f32 -> bf16 staging
    int packed = -1;        // index into packed
  };
  std::vector<Packed> packed;  // one per distinct weight layout
  std::map<int, Prim> by_m;
  std::vector<float> zeros;  // bias when none is given (one primitive per M)
};

const char* GemmBackend() { return "onednn"; }

bool Bf16GemmSupported() {
  static const bool ok = [] {
    using dt = dnnl::memory::data_type;
    using tag = dnnl::memory::format_tag;
    try {
      dnnl::memory::desc a({4, 8}, dt::bf16, tag::ab), w({8, 4}, dt::bf16, tag::any), y({4, 4}, dt::f32, tag::ab);
      dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(a, w, y), Engine());
      return true;
    } catch (const dnnl::error&) {
      return false;
    }
  }();
  return ok;
}
#else
struct DenseWeight::Impl {};
const char* GemmBackend() { return "eigen"; }
bool Bf16GemmSupported() { return false; }
#endif

DenseWeight::DenseWeight() = default;
DenseWeight::~DenseWeight() = default;
DenseWeight::DenseWeight(DenseWeight&&) noexcept = default;
DenseWeight& DenseWeight::operator=(DenseWeight&&) noexcept = default;

void DenseWeight::Set(Mat w, GemmPrecision precision) {
  w_ = std::move(w);
  precision_ = precision == GemmPrecision::kBF16 && !Bf16GemmSupported() ? GemmPrecision::kF32 : precision;
  impl_.reset();
}

void DenseWeight::Apply(const float* x, int M, const float* bias, float* y) {
  const int N = out(), K = in();
  if (M <= 0) return;
#ifdef LAMEM_HAVE_DNNL
  using dt = dnnl::memory::data_type;
  using tag = dnnl::memory::format_tag;
  if (!impl_) {
    impl_ = std::make_unique<Impl>();
    impl_->zeros.assign(N, 0.f);
  }
  // Same team size at creation and execution: the primitive is built for it.
  ScopedThreads threads(static_cast<long long>(M) * N * K < kSerialMacs);
  auto it = impl_->by_m.find(M);
  if (it == impl_->by_m.end()) {
    const dt wdt = precision_ == GemmPrecision::kBF16 ? dt::bf16 : dt::f32;
    const dt sdt = wdt;  // bf16 matmul wants bf16 activations too
    dnnl::memory::desc src_md({M, K}, sdt, tag::ab);
    dnnl::memory::desc w_any({K, N}, wdt, tag::any);
    dnnl::memory::desc b_md({1, N}, dt::f32, tag::ab);
    dnnl::memory::desc dst_md({M, N}, dt::f32, tag::ab);
    dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(src_md, w_any, b_md, dst_md), Engine());
    Impl::Prim p;
    p.mm = dnnl::matmul(pd);
    // W [N,K] row-major is the [K,N] matrix with format "ba".
    for (size_t i = 0; i < impl_->packed.size(); ++i)
      if (impl_->packed[i].md == pd.weights_desc()) p.packed = static_cast<int>(i);
    if (p.packed < 0) {
      dnnl::memory user({{K, N}, dt::f32, tag::ba}, Engine(), const_cast<float*>(w_.data()));
      dnnl::memory dst(pd.weights_desc(), Engine());
      dnnl::reorder(user, dst).execute(Stream(), user, dst);
      Stream().wait();
      impl_->packed.push_back({pd.weights_desc(), dst});
      p.packed = static_cast<int>(impl_->packed.size()) - 1;
    }
    if (sdt == dt::f32) {
      p.src = dnnl::memory(src_md, Engine(), DNNL_MEMORY_NONE);
    } else {
      p.src = dnnl::memory(src_md, Engine());  // bf16 staging buffer, owned
      p.user_src = dnnl::memory({{M, K}, dt::f32, tag::ab}, Engine(), DNNL_MEMORY_NONE);
      p.to_bf16 = dnnl::reorder(p.user_src, p.src);
    }
    p.dst = dnnl::memory(dst_md, Engine(), DNNL_MEMORY_NONE);
    p.bias = dnnl::memory(b_md, Engine(), DNNL_MEMORY_NONE);
    it = impl_->by_m.emplace(M, std::move(p)).first;
  }
  Impl::Prim& p = it->second;
  if (precision_ == GemmPrecision::kBF16) {
    p.user_src.set_data_handle(const_cast<float*>(x));
    const dnnl_exec_arg_t rargs[2] = {{DNNL_ARG_FROM, p.user_src.get()}, {DNNL_ARG_TO, p.src.get()}};
    dnnl_primitive_execute(p.to_bf16.get(), Stream().get(), 2, rargs);
  } else {
    p.src.set_data_handle(const_cast<float*>(x));
  }
  p.dst.set_data_handle(y);
  p.bias.set_data_handle(const_cast<float*>(bias ? bias : impl_->zeros.data()));
  // The C API with a fixed argument array: the C++ execute() would build a
  // std::unordered_map of arguments on every call.
  const dnnl_exec_arg_t args[4] = {{DNNL_ARG_SRC, p.src.get()},
                                   {DNNL_ARG_WEIGHTS, impl_->packed[p.packed].mem.get()},
                                   {DNNL_ARG_BIAS, p.bias.get()},
                                   {DNNL_ARG_DST, p.dst.get()}};
  dnnl_primitive_execute(p.mm.get(), Stream().get(), 4, args);
#else
  Eigen::Map<const RowMat> X(x, M, K);
  Eigen::Map<const RowMat> W(w_.data(), N, K);
  Eigen::Map<RowMat> Y(y, M, N);
  Y.noalias() = X * W.transpose();
  if (bias) Y.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(bias, N);
#endif
}

}  // namespace lamem::nn
