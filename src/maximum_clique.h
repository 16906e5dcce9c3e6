#ifndef CERTREG_MAXIMUM_CLIQUE_H
#define CERTREG_MAXIMUM_CLIQUE_H

/* A maximum clique by Cliquer, whose headers are C only (they use `new` as a name). Internal to
 * the library. Cliquer keeps its search state in static variables: callers serialise calls. */

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The vertices of a maximum clique of the undirected graph on vertex_count vertices whose
 * adjacency is the bit matrix `rows` (row i at rows + i * words; bit j % 64 of its word j / 64 set
 * when i ~ j; symmetric, no loops) into members (room for vertex_count), ascending; returns their
 * count, or -1 when Cliquer cannot allocate the graph. */
int certreg_maximum_clique(int vertex_count, const uint64_t* rows, int words, int* members);

#ifdef __cplusplus
}
#endif

#endif
