#ifndef CERTREG_MAXIMUM_CLIQUE_H
#define CERTREG_MAXIMUM_CLIQUE_H

/* A maximum clique by Cliquer, whose headers are C only (they use `new` as a name). Internal to
 * the library. Cliquer keeps its search state in static variables: callers serialise calls. */

#ifdef __cplusplus
extern "C" {
#endif

/* The vertices of a clique of at least min_size vertices (a maximum clique when min_size is 0) of
 * the undirected graph on vertex_count vertices with the edges (edges[2k], edges[2k + 1]),
 * k < edge_count, into members (room for vertex_count), ascending; returns their count: 0 when
 * there is no such clique, -1 when Cliquer cannot allocate the graph. */
int certreg_maximum_clique(int vertex_count, const int* edges, long edge_count, int min_size,
                           int* members);

#ifdef __cplusplus
}
#endif

#endif
