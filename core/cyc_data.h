/*
 * cyc_data.h - internal: the built-in cycle table, generated at build time by
 * tools/gen_cycles.c from cycles/NAME.csv into cyc_data.c. Immutable static data.
 */
#ifndef CYC_DATA_H
#define CYC_DATA_H

#include "cyc.h"

extern const cyc_trace cyc_data[];
extern const size_t cyc_data_count;

#endif
