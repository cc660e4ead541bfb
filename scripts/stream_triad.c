/* STREAM-like triad a[i] = b[i] + s c[i] over arrays far larger than the caches; prints the best
   bandwidth in GB/s (3 arrays x 8 bytes per element) over several repetitions. Used by
   scripts/bench_fluid to compare the PPE's sparse products with the machine's memory bandwidth. */
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv) {
  const long n = argc > 1 ? atol(argv[1]) : 40000000L;
  const int repeats = 10;
  double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b), *c = malloc(n * sizeof *c);
  if (!a || !b || !c) return 1;
#pragma omp parallel for
  for (long i = 0; i < n; ++i) { a[i] = 0.0; b[i] = 1.0; c[i] = 2.0; }
  double best = 1e30;
  for (int r = 0; r < repeats; ++r) {
    const double t0 = omp_get_wtime();
#pragma omp parallel for
    for (long i = 0; i < n; ++i) a[i] = b[i] + 3.0 * c[i];
    const double t = omp_get_wtime() - t0;
    if (t < best) best = t;
  }
  printf("%.3f\n", 3.0 * 8.0 * n / best / 1e9);
  const int ok = a[n / 2] == 7.0; /* b + 3 c: also keeps the compiler from dropping the work */
  free(a); free(b); free(c);
  return ok ? 0 : 1;
}
