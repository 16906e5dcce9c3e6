#include "maximum_clique.h"

#include <cliquer/cliquer.h>

int certreg_maximum_clique(int vertex_count, const int* edges, long edge_count, int min_size,
                           int* members) {
  graph_t* graph = graph_new(vertex_count);
  if (graph == NULL) return -1;
  for (long k = 0; k < edge_count; ++k) GRAPH_ADD_EDGE(graph, edges[2 * k], edges[2 * k + 1]);
  clique_options options = *clique_default_options;
  options.time_function = NULL; /* the default prints progress to stderr */
  set_t clique = min_size > vertex_count
                    ? NULL
                    : clique_unweighted_find_single(graph, min_size, 0, FALSE, &options);
  int size = 0;
  for (int v = 0; clique != NULL && v < vertex_count; ++v) {
    if (SET_CONTAINS(clique, v)) members[size++] = v;
  }
  if (clique != NULL) set_free(clique);
  graph_free(graph);
  return size;
}
