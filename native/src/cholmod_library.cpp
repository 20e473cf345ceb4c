// Internal: CHOLMOD opened at run time, bound to its own SuiteSparse and to nothing the host
// process has loaded.
//
// Blender 5.2 links SuiteSparse 7 (libcholmod.so.5) itself. With the module linked to CHOLMOD
// the usual way, the dynamic loader bound the module's cholmod_* calls to Blender's copy first
// (the global scope comes before a dlopen'ed object's own libraries), whose cholmod_common is
// not the one of the headers we compile against: a crash in cholmod_free_factor. So the
// CHOLMOD of those headers (TETDEFORM_CHOLMOD_SONAME, found through the caller's RPATH, i.e.
// the zip's lib/, or the system's) is dlopen'ed with RTLD_DEEPBIND, which binds it and the
// libraries it loads (AMD, COLAMD, SuiteSparse_config...) to one another before the global
// scope, and the functions Eigen's CholmodSupport calls are defined here, hidden (bound inside
// our own binary, never to a host's symbol of the same name), forwarding to it. Opening a whole
// Python module with RTLD_DEEPBIND is no alternative: C++ objects made by libstdc++ with
// Blender's operator new were then freed by ours (munmap_chunk(): invalid pointer).
#ifdef TETDEFORM_HAVE_CHOLMOD
#include <cholmod.h>
#include <dlfcn.h>

#include <stdexcept>
#include <string>

#if defined(__SANITIZE_ADDRESS__)
#define TETDEFORM_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TETDEFORM_ASAN 1
#endif
#endif

namespace {

struct Cholmod {
  decltype(&::cholmod_start) start;
  decltype(&::cholmod_finish) finish;
  decltype(&::cholmod_analyze) analyze;
  decltype(&::cholmod_factorize_p) factorize_p;
  decltype(&::cholmod_solve) solve;
  decltype(&::cholmod_free_factor) free_factor;
  decltype(&::cholmod_free_dense) free_dense;
};

template <typename F>
void bind(void* library, const char* name, F& function) {
  function = reinterpret_cast<F>(dlsym(library, name));
  if (function == nullptr)
    throw std::runtime_error(std::string("CHOLMOD: ") + TETDEFORM_CHOLMOD_SONAME + " has no " +
                             name);
}

Cholmod open() {
  int flags = RTLD_NOW | RTLD_LOCAL;
#ifndef TETDEFORM_ASAN
  flags |= RTLD_DEEPBIND;  // AddressSanitizer refuses it; its test runs have no other CHOLMOD
#endif
  void* library = dlopen(TETDEFORM_CHOLMOD_SONAME, flags);
  if (library == nullptr)
    throw std::runtime_error(std::string("cannot load CHOLMOD, the sparse Cholesky: ") +
                             dlerror());
  Cholmod c{};
  bind(library, "cholmod_start", c.start);
  bind(library, "cholmod_finish", c.finish);
  bind(library, "cholmod_analyze", c.analyze);
  bind(library, "cholmod_factorize_p", c.factorize_p);
  bind(library, "cholmod_solve", c.solve);
  bind(library, "cholmod_free_factor", c.free_factor);
  bind(library, "cholmod_free_dense", c.free_dense);
  return c;  // the library stays open for the life of the process
}

const Cholmod& cholmod() {
  static const Cholmod c = open();
  return c;
}

}  // namespace

#define TETDEFORM_HIDDEN __attribute__((visibility("hidden")))

extern "C" {

TETDEFORM_HIDDEN int cholmod_start(cholmod_common* common) { return cholmod().start(common); }

TETDEFORM_HIDDEN int cholmod_finish(cholmod_common* common) { return cholmod().finish(common); }

TETDEFORM_HIDDEN cholmod_factor* cholmod_analyze(cholmod_sparse* A, cholmod_common* common) {
  return cholmod().analyze(A, common);
}

TETDEFORM_HIDDEN int cholmod_factorize_p(cholmod_sparse* A, double beta[2], int* fset,
                                         size_t fsize, cholmod_factor* L,
                                         cholmod_common* common) {
  return cholmod().factorize_p(A, beta, fset, fsize, L, common);
}

TETDEFORM_HIDDEN cholmod_dense* cholmod_solve(int sys, cholmod_factor* L, cholmod_dense* B,
                                              cholmod_common* common) {
  return cholmod().solve(sys, L, B, common);
}

TETDEFORM_HIDDEN int cholmod_free_factor(cholmod_factor** L, cholmod_common* common) {
  return cholmod().free_factor(L, common);
}

TETDEFORM_HIDDEN int cholmod_free_dense(cholmod_dense** X, cholmod_common* common) {
  return cholmod().free_dense(X, common);
}

}  // extern "C"
#endif  // TETDEFORM_HAVE_CHOLMOD
