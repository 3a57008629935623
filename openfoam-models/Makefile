# Builds the OpenFOAM side against Debian's OpenFOAM v1912 with the flags of Debian's own build
# (label 32 bit, double precision), and links the Rust coupling library (cxx bridge) into it.
#   make -C openfoam-models          -> build/lib/libcfdDemCouplingModels.so, build/bin/cfdDemPisoFoam,
#                                       build/bin/voidageAccuracyFoam
# FOAM_SRC: the OpenFOAM v1912 source tree with lnInclude folders (scripts/setup.sh makes it).

ROOT      := $(abspath $(CURDIR)/..)
FOAM_SRC  ?= $(ROOT)/.cache/openfoam-src/src
BUILD     := $(ROOT)/build
OBJ       := $(BUILD)/obj
TARGET    := $(ROOT)/target
RUST_LIB  := $(TARGET)/release/libcoupling_shim.a
CXXBRIDGE := $(TARGET)/cxxbridge

CXX       := g++
CXXFLAGS  := -std=c++14 -m64 -pthread -O3 -fPIC -ftemplate-depth-100 \
             -DOPENFOAM=1912 -DWM_DP -DWM_LABEL_SIZE=32 -DNoRepository \
             -Wall -Wextra -Wold-style-cast -Wnon-virtual-dtor -Wno-unused-parameter \
             -Wno-invalid-offsetof -Wno-attributes -Wno-unknown-pragmas
MPI_INC   := -I/usr/lib/x86_64-linux-gnu/openmpi/include -DOMPI_SKIP_MPICXX

MODEL_DIRS := liggghts coupling \
              voidFractionModels/voidFractionModel voidFractionModels/centre \
              voidFractionModels/diffusion voidFractionModels/divided \
              interpolationModels/sizeWeighted ../cpp-shim/include \
              interpolationModels/interpolationModel interpolationModels/cellValue \
              forceModels/forceModel forceModels/ErgunWenYuDrag forceModels/pressureGradient \
              forceModels/Archimedes forceModels/virtualMass

INCLUDES  := $(addprefix -I,$(MODEL_DIRS)) -I$(CXXBRIDGE) \
             -I$(FOAM_SRC)/finiteVolume/lnInclude -I$(FOAM_SRC)/meshTools/lnInclude \
             -I$(FOAM_SRC)/surfMesh/lnInclude \
             -I$(FOAM_SRC)/OpenFOAM/lnInclude -I$(FOAM_SRC)/OSspecific/POSIX/lnInclude

MODEL_SRCS := $(foreach d,$(MODEL_DIRS),$(wildcard $(d)/*.C))
MODEL_OBJS := $(patsubst %.C,$(OBJ)/%.o,$(MODEL_SRCS))
SOLVER_DIR := solvers/cfdDemPisoFoam
SOLVER_OBJ := $(OBJ)/$(SOLVER_DIR)/cfdDemPisoFoam.o

FOAM_LIBS := -lfiniteVolume -lmeshTools -lOpenFOAM -ldl -lm
MODEL_LIB := $(BUILD)/lib/libcfdDemCouplingModels.so
SOLVER    := $(BUILD)/bin/cfdDemPisoFoam
# Utilities: one source file each, linked to the model library like the solver.
UTILITY_NAMES := voidageAccuracyFoam
UTILITIES := $(addprefix $(BUILD)/bin/,$(UTILITY_NAMES))
UTILITY_OBJS := $(foreach u,$(UTILITY_NAMES),$(OBJ)/utilities/$(u)/$(u).o)

.PHONY: all clean
all: $(SOLVER) $(UTILITIES)

# cxx writes the bridge header next to the static library; both come from one cargo build.
$(CXXBRIDGE)/coupling-shim/src/lib.rs.h: $(RUST_LIB)

$(OBJ)/liggghts/%.o: liggghts/%.C $(CXXBRIDGE)/coupling-shim/src/lib.rs.h
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) $(MPI_INC) $(INCLUDES) -MMD -MP -c $< -o $@

$(OBJ)/%.o: %.C $(CXXBRIDGE)/coupling-shim/src/lib.rs.h
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) $(INCLUDES) -I$(SOLVER_DIR) -MMD -MP -c $< -o $@

# The Rust static library goes into the model library only (one Rust staticlib per binary).
$(MODEL_LIB): $(MODEL_OBJS) $(RUST_LIB)
	@mkdir -p $(dir $@)
	$(CXX) -shared -Xlinker --add-needed -Xlinker --no-as-needed $(MODEL_OBJS) \
	    -Wl,--whole-archive $(RUST_LIB) -Wl,--no-whole-archive \
	    -lliggghts -lmpi $(FOAM_LIBS) -lpthread -ldl -lgcc_s -lutil -lrt -o $@

$(SOLVER): $(SOLVER_OBJ) $(MODEL_LIB)
	@mkdir -p $(dir $@)
	$(CXX) -Xlinker --add-needed -Xlinker --no-as-needed $(SOLVER_OBJ) \
	    -L$(BUILD)/lib -lcfdDemCouplingModels -Wl,-rpath,$(BUILD)/lib $(FOAM_LIBS) -o $@

define utility_rule
$(BUILD)/bin/$(1): $(OBJ)/utilities/$(1)/$(1).o $(MODEL_LIB)
	@mkdir -p $$(dir $$@)
	$(CXX) -Xlinker --add-needed -Xlinker --no-as-needed $$< \
	    -L$(BUILD)/lib -lcfdDemCouplingModels -Wl,-rpath,$(BUILD)/lib -lsurfMesh $(FOAM_LIBS) -o $$@
endef
$(foreach u,$(UTILITY_NAMES),$(eval $(call utility_rule,$(u))))

clean:
	rm -rf $(OBJ) $(BUILD)/lib $(BUILD)/bin

-include $(MODEL_OBJS:.o=.d) $(SOLVER_OBJ:.o=.d) $(UTILITY_OBJS:.o=.d)
