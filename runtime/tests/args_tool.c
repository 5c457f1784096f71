/* args_tool.c - run dcc_parse_args on this program's command line.
 *
 * Inputs: niter (int, 10), eps (real, 0.5), pos (vec3, 1 2 3), flag (bool,
 * false), label (string, "abc"), vol (image file, required), iso (real,
 * required).  The environment variable ARGS_VARIANT selects the outputs:
 * "one" (default: output "out"), "many" (outputs "a" and "b"), or "shadow"
 * (one output, plus int inputs named "n" and "l" that shadow -n and -l).
 * Prints every value after parsing; exit 0 (parsed), 10 (help), 2 (error). */
#include "dcc/runtime.h"

#include <stdlib.h>
#include <string.h>

static void print_arg(const dcc_arg *a)
{
  printf("%s", a->name);
  for (int k = 0; k < a->count; k++) {
    putchar(' ');
    switch (a->kind) {
    case DCC_ARG_BOOL: dcc_print_bool(stdout, ((int32_t *)a->dest)[k]); break;
    case DCC_ARG_INT: dcc_print_int(stdout, ((dcc_int *)a->dest)[k]); break;
    case DCC_ARG_REAL: dcc_print_real(stdout, ((dcc_real *)a->dest)[k]); break;
    default: printf("%s", ((const char **)a->dest)[k] ? ((const char **)a->dest)[k] : "(null)");
    }
  }
  printf(" set %d\n", a->is_set);
}

int main(int argc, char **argv)
{
  const char *variant = getenv("ARGS_VARIANT") ? getenv("ARGS_VARIANT") : "one";
  dcc_int niter = 10, n = 4, l = 5;
  dcc_real eps = 0.5, pos[3] = {1, 2, 3}, iso = 0;
  int32_t flag = 0;
  const char *label = "abc", *vol = NULL;
  dcc_arg inputs[9] = {
    {"niter", "number of iterations", "int", DCC_ARG_INT, 1, 1, &niter, 0, NULL},
    {"eps", "step size", "real", DCC_ARG_REAL, 1, 1, &eps, 0, NULL},
    {"pos", "start position", "vec3", DCC_ARG_REAL, 3, 1, pos, 0, NULL},
    {"flag", "enable the flag", "bool", DCC_ARG_BOOL, 1, 1, &flag, 0, NULL},
    {"label", "a label", "string", DCC_ARG_STRING, 1, 1, &label, 0, NULL},
    {"vol", "input volume", "image(3)[]", DCC_ARG_FILE, 1, 0, &vol, 0, NULL},
    {"iso", "isovalue to extract", "real", DCC_ARG_REAL, 1, 0, &iso, 0, NULL},
    {"n", "shadowing n", "int", DCC_ARG_INT, 1, 1, &n, 0, NULL},
    {"l", "shadowing l", "int", DCC_ARG_INT, 1, 1, &l, 0, NULL},
  };
  int ninputs = strcmp(variant, "shadow") == 0 ? 9 : 7;
  dcc_output_arg outputs[2] = {{"out", "out.nrrd", NULL}, {"b", "b.nrrd", NULL}};
  if (strcmp(variant, "many") == 0)
    outputs[0] = (dcc_output_arg){"a", "a.nrrd", NULL};
  int noutputs = strcmp(variant, "many") == 0 ? 2 : 1;
  dcc_run_opts opts;
  int rc = dcc_parse_args(argc, argv, "args_tool", "Test program for dcc_parse_args.", inputs,
                          ninputs, outputs, noutputs, &opts);
  if (rc != 0)
    return rc == 1 ? 10 : 2;
  for (int i = 0; i < ninputs; i++)
    print_arg(&inputs[i]);
  printf("limit %u nworkers %d verbose %d timing %d print %s\n", opts.limit, opts.nworkers,
         opts.verbose, opts.timing, opts.print_file ? opts.print_file : "(null)");
  for (int i = 0; i < noutputs; i++)
    printf("output %s %s\n", outputs[i].name, outputs[i].path);
  return 0;
}
