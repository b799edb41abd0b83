/* Internal: the communicator of the run's ranks (the world, or the group hf_par_split made),
 * for the code that talks MPI itself (domain.c). */
#ifndef HF_PAR_PAR_MPI_H
#define HF_PAR_PAR_MPI_H

#include <mpi.h>

MPI_Comm hf_par_comm(void);

#endif
