# @BANNER@
# libauvpolar.a and the Section 4 example. `make SINGLE=1` builds everything in float.
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
ifeq ($(SINGLE),1)
CFLAGS += -DAUVPOLAR_SINGLE -fsingle-precision-constant
endif
AR ?= ar
OBJS = auvpolar.o auvpolar_kernels.o

all: libauvpolar.a example

%.o: %.c auvpolar.h auvpolar_kernels.h auvpolar_types.h
	$(CC) $(CFLAGS) -c $< -o $@

libauvpolar.a: $(OBJS)
	$(AR) rcs $@ $(OBJS)

example: example.c libauvpolar.a
	$(CC) $(CFLAGS) example.c libauvpolar.a -lm -o $@

clean:
	rm -f $(OBJS) libauvpolar.a example

.PHONY: all clean
