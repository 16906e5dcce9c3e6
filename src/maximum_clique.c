#include "maximum_clique.h"

#include <cliquer/cliquer.h>
#include <math.h>
#include <string.h>

/* Cliquer's sets are arrays of 64-bit words, element a at bit a % 64 of word a / 64 (set.h):
 * the layout of `rows`, which is copied in whole. */
_Static_assert(sizeof(setelement) == sizeof(uint64_t) && ELEMENTSIZE == 64,
               "Cliquer's sets are not arrays of 64-bit words");

static graph_t* newGraph(int vertex_count, const uint64_t* rows, int words) {
  graph_t* graph = graph_new(vertex_count);
  if (graph == NULL) return NULL;
  for (int i = 0; i < vertex_count; ++i) {
    memcpy(graph->edges[i], rows + (long)i * words, (size_t)words * sizeof(uint64_t));
  }
  return graph;
}

static int setMembers(set_t set, int vertex_count, int* members) {
  int size = 0;
  for (int v = 0; v < vertex_count; ++v) {
    if (SET_CONTAINS(set, v)) members[size++] = v;
  }
  return size;
}

/* Replaces Cliquer's default, which prints progress to stderr: stops the search when it has
 * run longer than the seconds clique_options::user_data points to. */
static boolean withinTime(int level, int i, int n, int max, double cpu_time, double real_time,
                          clique_options* options) {
  (void)level, (void)i, (void)n, (void)max, (void)cpu_time;
  return real_time <= *(const double*)options->user_data ? TRUE : FALSE;
}

int certreg_maximum_clique(int vertex_count, const uint64_t* rows, int words, double seconds,
                           int* members) {
  if (vertex_count <= 0) return 0;
  graph_t* graph = newGraph(vertex_count, rows, words);
  if (graph == NULL) return -1;
  clique_options options = *clique_default_options;
  options.time_function = isinf(seconds) ? NULL : withinTime; /* times() is a system call */
  options.user_data = &seconds;
  set_t clique = clique_unweighted_find_single(graph, 0, 0, FALSE, &options);
  int size = 0;
  if (clique != NULL) {
    size = setMembers(clique, vertex_count, members);
    set_free(clique);
  }
  graph_free(graph);
  return size;
}
