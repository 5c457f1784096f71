/* nrrd_read.h - internal interface of the NRRD reader (not for generated code).
 *
 * Reading is split in three steps: nrrd_header.c parses the text header into
 * an nrrd_header (validating every field it records), nrrd_data.c decodes
 * the samples into dcc_real (or, for exact integer sequences, into the
 * file's own sample type), and image.c normalizes the axes into Diderot's
 * world space (seq.c checks the layout of a dynamic sequence instead).
 * Every step reports failures through nrrd_fail*, which write one line
 * "input 'NAME': ..." into the caller's buffer and return -1.
 */
#ifndef DCC_NRRD_READ_H
#define DCC_NRRD_READ_H

#include "dcc/runtime.h"

#define NRRD_DIM_MAX 16       /* teem's NRRD_DIM_MAX */
#define NRRD_SPACE_DIM_MAX 8  /* teem's NRRD_SPACE_DIM_MAX */

#ifdef __GNUC__
#define NRRD_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define NRRD_PRINTF(a, b)
#endif

typedef enum {
  NT_INT8, NT_UINT8, NT_INT16, NT_UINT16, NT_INT32, NT_UINT32,
  NT_INT64, NT_UINT64, NT_FLOAT, NT_DOUBLE
} nrrd_type;

typedef enum { NE_RAW, NE_ASCII, NE_HEX, NE_GZIP } nrrd_encoding;
typedef enum { NEND_UNSET, NEND_LITTLE, NEND_BIG } nrrd_endian;
typedef enum { NC_UNKNOWN, NC_NODE, NC_CELL } nrrd_center;

/* An axis kind.  `domain` kinds (and a missing kind) are space axes;
 * `size` is the axis size the kind implies (0: any); `component` marks the
 * kinds Diderot accepts for the voxel-component axis. */
typedef struct {
  const char *name;
  int domain;
  int size;
  int component;
} nrrd_kind;

typedef struct {
  int dim;                                  /* number of axes */
  size_t size[NRRD_DIM_MAX];
  const nrrd_kind *kind[NRRD_DIM_MAX];      /* NULL: unknown ("???", "none", absent) */
  double spacing[NRRD_DIM_MAX];             /* NaN when absent */
  double min[NRRD_DIM_MAX], max[NRRD_DIM_MAX];
  nrrd_center center[NRRD_DIM_MAX];
  int space_dim;                            /* 0: no space given */
  int has_dir[NRRD_DIM_MAX];                /* 0 for "none" or absent */
  double dir[NRRD_DIM_MAX][NRRD_SPACE_DIM_MAX];
  int has_origin;
  double origin[NRRD_SPACE_DIM_MAX];
  nrrd_type type;
  nrrd_encoding encoding;
  nrrd_endian endian;
  long long byte_skip;                      /* -1: data is the last bytes of the file */
  long long line_skip;
  char *data_file;                          /* detached data, resolved path; NULL: attached */
  size_t data_offset;                       /* attached data starts here in the header file */
  unsigned seen;                            /* bit per field id, to reject duplicates */
  int allow_empty;                          /* parse option: axis sizes may be 0 (sequences) */
} nrrd_header;

typedef struct {
  const char *input;  /* Diderot input name, for messages */
  const char *path;   /* the header file */
  char *err;
  size_t errlen;
} nrrd_ctx;

/* "input 'NAME': <msg>" */
int nrrd_fail(const nrrd_ctx *c, const char *fmt, ...) NRRD_PRINTF(2, 3);
/* "input 'NAME': 'PATH' <msg>" */
int nrrd_fail_file(const nrrd_ctx *c, const char *fmt, ...) NRRD_PRINTF(2, 3);

size_t nrrd_type_size(nrrd_type t);
const char *nrrd_type_name(nrrd_type t);

/* Reads a whole file (the header file, or with `data` set the detached data
 * file of c->path); *bytes is malloc'd (free it).  0 or -1 with message. */
int nrrd_read_file(const nrrd_ctx *c, const char *path, int data, unsigned char **bytes, size_t *len);
/* Reads all of standard input the same way (for the path "-"). */
int nrrd_read_stdin(const nrrd_ctx *c, unsigned char **bytes, size_t *len);

/* Parses and validates the header at the start of buf[0..len). */
int nrrd_parse_header(const nrrd_ctx *c, const unsigned char *buf, size_t len, nrrd_header *h);
/* The same with options: NRRD_ALLOW_EMPTY accepts axis sizes of 0 (an empty
 * sequence); nrrd_parse_header(...) is nrrd_parse_header_opts(..., 0). */
#define NRRD_ALLOW_EMPTY 1u
int nrrd_parse_header_opts(const nrrd_ctx *c, const unsigned char *buf, size_t len, nrrd_header *h,
                           unsigned flags);
void nrrd_header_free(nrrd_header *h);
/* Number of samples the header describes (product of the sizes). */
size_t nrrd_header_count(const nrrd_header *h);

/* Fails ("has truncated data") when the header claims more than 64 MiB of samples and
 * far more than its data (attached after data_offset in file[0..len), or detached) can
 * hold: called before allocating for them. */
int nrrd_check_data_size(const nrrd_ctx *c, const nrrd_header *h, size_t len);

/* Decodes exactly `count` samples into out.  `file`/`len` hold the header
 * file (used when the data is attached); a detached data file is read here. */
int nrrd_read_data(const nrrd_ctx *c, const nrrd_header *h, const unsigned char *file,
                   size_t len, size_t count, dcc_real *out);
/* The same, but without conversion: out receives count samples of the
 * header's own type (int8_t .. uint64_t, float, double; out holds
 * count * nrrd_type_size(h->type) bytes) in host byte order.  Ascii values
 * of an integer type are parsed exactly (an integral value such as "3.0" or
 * "1e3" is accepted); one that is not an integer, or not in the type's
 * range, is an error. */
int nrrd_read_data_native(const nrrd_ctx *c, const nrrd_header *h, const unsigned char *file,
                          size_t len, size_t count, void *out);

#endif /* DCC_NRRD_READ_H */
