#ifndef CERTREG_MAXIMUM_CLIQUE_H
#define CERTREG_MAXIMUM_CLIQUE_H

/* Cliques by Cliquer, whose headers are C only (they use `new` as a name). Internal to the
 * library. Cliquer keeps its search state in static variables: callers serialise calls.
 *
 * Graphs are undirected, on vertex_count vertices, given by the bit matrix `rows` (row i at
 * rows + i * words; bit j % 64 of its word j / 64 set when i ~ j; symmetric, no loops). */

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The vertices of a maximum clique into members (room for vertex_count), ascending; returns
 * their count; 0 when there are no vertices or the search took longer than `seconds` (Cliquer
 * checks the time after each vertex of its outer loop, so that limit is approximate); -1 when
 * Cliquer cannot allocate the graph. */
int certreg_maximum_clique(int vertex_count, const uint64_t* rows, int words, double seconds,
                           int* members);

#ifdef __cplusplus
}
#endif

#endif
