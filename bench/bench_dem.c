/* Stand-alone DEM benchmark: the same as `hopperflow bench dem ...` (app/cmd_bench.c). */
#include "commands.h"

int main(int argc, char **argv)
{
    char *args[64];
    int n = 0;
    args[n++] = "bench";
    args[n++] = "dem";
    for (int i = 1; i < argc && n < 63; i++)
        args[n++] = argv[i];
    args[n] = 0;
    return hf_cmd_bench(n, args);
}
