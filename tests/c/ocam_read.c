/* Reads calib/pal_ocam.txt files with C's stdio the way OCamCalib's C
 * reader (get_ocam_model in its ocam_functions.c) takes them apart: per
 * section one fgets for the comment line, fscanf("\n") for the blank line,
 * then the numbers with %d and %lf. Checks what that reader would read: the
 * counts within its 64-term arrays, every number parsed, the image size, and
 * the centre inside the image. Exit 1 on the first file that fails.
 * Usage: ocam_read FILE... */
#include <stdio.h>

#define MAX_TERMS 64

static int polynomial(FILE *f, const char *what, int *n, double *terms) {
    if (fscanf(f, "%d", n) != 1 || *n < 1 || *n > MAX_TERMS) {
        printf("%s: term count unreadable or outside 1..%d\n", what, MAX_TERMS);
        return 0;
    }
    for (int i = 0; i < *n; i++) {
        if (fscanf(f, " %lf", &terms[i]) != 1) {
            printf("%s: term %d unreadable\n", what, i);
            return 0;
        }
    }
    return 1;
}

static int read_one(const char *path) {
    char line[1024];
    double ss[MAX_TERMS], invpol[MAX_TERMS], row, col, c, d, e;
    int nss, ninv, height, width;
    FILE *f = fopen(path, "r");
    if (!f) {
        printf("%s: cannot open\n", path);
        return 0;
    }
    int ok = fgets(line, sizeof line, f) && fscanf(f, "\n") == 0 && polynomial(f, "ss", &nss, ss);
    ok = ok && fscanf(f, "\n") == 0 && fgets(line, sizeof line, f) && fscanf(f, "\n") == 0 &&
         polynomial(f, "invpol", &ninv, invpol);
    ok = ok && fscanf(f, "\n") == 0 && fgets(line, sizeof line, f) && fscanf(f, "\n") == 0 &&
         fscanf(f, "%lf %lf\n", &row, &col) == 2;
    ok = ok && fgets(line, sizeof line, f) && fscanf(f, "\n") == 0 &&
         fscanf(f, "%lf %lf %lf\n", &c, &d, &e) == 3;
    ok = ok && fgets(line, sizeof line, f) && fscanf(f, "\n") == 0 &&
         fscanf(f, "%d %d", &height, &width) == 2;
    fclose(f);
    if (!ok || width <= 0 || height <= 0 || row <= 0 || row >= height || col <= 0 || col >= width) {
        printf("%s: not read as OCamCalib's C reader reads it\n", path);
        return 0;
    }
    printf("%s: ss %d terms, invpol %d terms (first %.17g), centre (%.6f, %.6f), affine %.6f %.6f %.6f, %d x %d\n",
           path, nss, ninv, invpol[0], row, col, c, d, e, width, height);
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        printf("usage: ocam_read FILE...\n");
        return 2;
    }
    for (int i = 1; i < argc; i++) {
        if (!read_one(argv[i])) return 1;
    }
    return 0;
}
