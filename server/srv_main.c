/*
 * srv_main.c - evtorqued: the HTTP daemon. Until the daemon lands it only answers --version
 * and --help, so that packaging and `make run` have a binary to start.
 */
#include "version.h"

#include <stdio.h>
#include <string.h>

int main(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--version")) {
            printf("evtorqued %s\n", EVTORQUE_VERSION);
            return 0;
        }
    }
    fprintf(stderr,
            "evtorqued %s: the HTTP service is not built yet in this version; "
            "use the evtorque CLI (evtorque --help)\n",
            EVTORQUE_VERSION);
    return 1;
}
