#include "maximum_clique.h"

#include <cliquer/cliquer.h>
#include <string.h>

/* Cliquer's sets are arrays of 64-bit words, element a at bit a % 64 of word a / 64 (set.h):
 * the layout of `rows`, which is copied in whole. */
_Static_assert(sizeof(setelement) == sizeof(uint64_t) && ELEMENTSIZE == 64,
               "Cliquer's sets are not arrays of 64-bit words");

int certreg_maximum_clique(int vertex_count, const uint64_t* rows, int words, int* members) {
  graph_t* graph = graph_new(vertex_count);
  if (graph == NULL) return -1;
  for (int i = 0; i < vertex_count; ++i) {
    memcpy(graph->edges[i], rows + (long)i * words, (size_t)words * sizeof(uint64_t));
  }
  clique_options options = *clique_default_options;
  options.time_function = NULL; /* the default prints progress to stderr */
  set_t clique = clique_unweighted_find_single(graph, 0, 0, FALSE, &options);
  int size = 0;
  for (int v = 0; clique != NULL && v < vertex_count; ++v) {
    if (SET_CONTAINS(clique, v)) members[size++] = v;
  }
  if (clique != NULL) set_free(clique);
  graph_free(graph);
  return size;
}
