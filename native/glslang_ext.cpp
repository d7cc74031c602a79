// fxc._glslang: glslang and SPIRV-Tools in process, for fxc/glslang.py.
//
// Built by `make setup` (see the Makefile) against Debian 12's static libraries
// (glslang-dev 12.0.0, spirv-tools 2023.1), the very code glslangValidator and spirv-val
// are built from. Every function returns what the command-line tool would have printed,
// byte for byte, so fxc/glslang.py parses one text format whichever way a stage was
// compiled:
//
//   compile(units, client, client_version, target_version, reflect, spirv)
//       -> (status, stdout, spirv_modules)
//     what `glslangValidator [-V --target-env ...] -l [-q] [-o F] unit...` does
//     (StandAlone.cpp's CompileAndLinkShaderUnits): `units` is a sequence of
//     (file name, stage, text) with stage "vert" or "frag"; `client` is 0 (GLSL
//     validation only, no SPIR-V) or 1 (EShClientVulkan) with the EShTarget* enums;
//     `reflect` is the reflection option mask for -q, or -1 for no -q; status is
//     glslangValidator's exit status (0, 2 compile failed, 3 link failed).
//   validate(module, env) -> (ok, output)   `spirv-val --target-env vulkan1.0` and its
//     messages as the CLI consumer prints them (stdout part, then stderr part)
//
// The GIL is released around all glslang and SPIRV-Tools work; glslang::InitializeProcess
// runs once, when the module is imported. glslang keeps its pool allocator per thread
// and guards its shared built-in symbol tables with a global lock, so calls from several
// threads run in parallel.
//
// glslang recurses once per level of the syntax tree (about 230 bytes of stack per level;
// `x+x+...+x` is one level per term), so a long expression that makes glslangValidator
// die of a stack overflow in its 8 MiB main thread would take fxc's whole process down
// with it here. A compile therefore runs where its texts cannot overflow the stack
// (`run_on_big_stack`): on the calling thread when what is left of that thread's stack
// is ample for texts of their size, as for every text fxc generates; else on a thread
// of its own with a 512 MiB stack (reserved, touched only as deep as the tree goes):
// fxc.glslang sends texts over NATIVE_MAX_TEXT characters to the CLI, and below that size
// a tree cannot be deep enough to overflow it. (A thread for every compile cost 0.2 ms of
// a 1-1.5 ms compile, and one kept for the next compile as much: the hand-over itself,
// a sleeping thread woken on another core with none of the compile's data in its caches.)

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <pthread.h>

#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include <glslang/build_info.h>
#include <glslang/Public/ResourceLimits.h>
#include <glslang/Public/ShaderLang.h>
#include <glslang/SPIRV/GlslangToSpv.h>
#include <glslang/SPIRV/Logger.h>
#include <spirv-tools/libspirv.hpp>

namespace {

struct Unit {
    std::string name;
    EShLanguage stage;
    std::string text;
};

struct CompileResult {
    int status = 0;
    std::string out;
    std::vector<std::vector<unsigned int>> modules;
};

// puts(): the string and a newline, only when non-empty (StandAlone's PutsIfNonEmpty).
void puts_if(std::string& out, const char* s) {
    if (s != nullptr && s[0] != '\0') {
        out += s;
        out += '\n';
    }
}

// TObjectReflection::dump(), into a string instead of stdout.
void dump_object(std::string& out, const glslang::TObjectReflection& o) {
    char buf[256];
    out += o.name;
    std::snprintf(buf, sizeof buf, ": offset %d, type %x, size %d, index %d, binding %d, stages %d",
                  o.offset, o.glDefineType, o.size, o.index, o.getBinding(), (int)o.stages);
    out += buf;
    if (o.counterIndex != -1) {
        std::snprintf(buf, sizeof buf, ", counter %d", o.counterIndex);
        out += buf;
    }
    if (o.numMembers != -1) {
        std::snprintf(buf, sizeof buf, ", numMembers %d", o.numMembers);
        out += buf;
    }
    if (o.arrayStride != 0) {
        std::snprintf(buf, sizeof buf, ", arrayStride %d", o.arrayStride);
        out += buf;
    }
    if (o.topLevelArrayStride != 0) {
        std::snprintf(buf, sizeof buf, ", topLevelArrayStride %d", o.topLevelArrayStride);
        out += buf;
    }
    out += '\n';
}

// TReflection::dump() through TProgram's accessors (vertex and fragment stages only, so
// there is never a compute local size to print).
void dump_reflection(std::string& out, const glslang::TProgram& p) {
    out += "Uniform reflection:\n";
    for (int i = 0; i < p.getNumUniformVariables(); ++i) dump_object(out, p.getUniform(i));
    out += "\nUniform block reflection:\n";
    for (int i = 0; i < p.getNumUniformBlocks(); ++i) dump_object(out, p.getUniformBlock(i));
    out += "\nBuffer variable reflection:\n";
    for (int i = 0; i < p.getNumBufferVariables(); ++i) dump_object(out, p.getBufferVariable(i));
    out += "\nBuffer block reflection:\n";
    for (int i = 0; i < p.getNumBufferBlocks(); ++i) dump_object(out, p.getBufferBlock(i));
    out += "\nPipeline input reflection:\n";
    for (int i = 0; i < p.getNumPipeInputs(); ++i) dump_object(out, p.getPipeInput(i));
    out += "\nPipeline output reflection:\n";
    for (int i = 0; i < p.getNumPipeOutputs(); ++i) dump_object(out, p.getPipeOutput(i));
    out += "\n";
}

// CompileAndLinkShaderUnits() of glslang 12.0.0's StandAlone.cpp, for the options fxc uses:
// no config file (default resources), default version 100, no preamble, no entry point
// override, no binding shifts; with a client, -V's SPIR-V and Vulkan rules and mapIO.
CompileResult compile_units(const std::vector<Unit>& units, int client, int client_version,
                            int target_version, int reflect, bool want_spirv) {
    CompileResult r;
    const bool spv = client != glslang::EShClientNone;
    EShMessages messages = EShMsgDefault;
    if (spv) {
        messages = (EShMessages)(messages | EShMsgSpvRules);
        if (client == glslang::EShClientVulkan)
            messages = (EShMessages)(messages | EShMsgVulkanRules);
    }
    bool compile_failed = false, link_failed = false;

    std::vector<std::unique_ptr<glslang::TShader>> shaders;
    // the program goes before the shaders (it may hold what it merged from them)
    auto program = std::make_unique<glslang::TProgram>();
    for (const Unit& u : units) {
        auto shader = std::make_unique<glslang::TShader>(u.stage);
        const char* text = u.text.c_str();  // NUL-terminated: a NUL ends it, as in the CLI
        const char* name = u.name.c_str();
        shader->setStringsWithLengthsAndNames(&text, nullptr, &name, 1);
        shader->setOverrideVersion(0);
        shader->setPreamble("");
        shader->setNoStorageFormat(false);
        shader->setNanMinMaxClamp(false);
        if (spv) {
            shader->setEnvInput(glslang::EShSourceGlsl, u.stage, (glslang::EShClient)client, 100);
            shader->setEnvClient((glslang::EShClient)client,
                                 (glslang::EShTargetClientVersion)client_version);
            shader->setEnvTarget(glslang::EShTargetSpv,
                                 (glslang::EShTargetLanguageVersion)target_version);
        }
        glslang::TShader::ForbidIncluder includer;
        if (!shader->parse(GetDefaultResources(), 100, false, messages, includer))
            compile_failed = true;
        program->addShader(shader.get());
        puts_if(r.out, name);
        puts_if(r.out, shader->getInfoLog());
        puts_if(r.out, shader->getInfoDebugLog());
        shaders.push_back(std::move(shader));
    }
    if (!program->link(messages)) link_failed = true;
    if (spv && !program->mapIO()) link_failed = true;
    puts_if(r.out, program->getInfoLog());
    puts_if(r.out, program->getInfoDebugLog());
    if (reflect >= 0) {
        program->buildReflection(reflect);
        dump_reflection(r.out, *program);
    }
    if (spv && want_spirv) {
        if (compile_failed || link_failed) {
            r.out += "SPIR-V is not generated for failed compile or link\n";
        } else {
            for (int stage = 0; stage < EShLangCount; ++stage) {
                glslang::TIntermediate* im = program->getIntermediate((EShLanguage)stage);
                if (im == nullptr) continue;
                std::vector<unsigned int> module;
                spv::SpvBuildLogger logger;
                glslang::SpvOptions options;
                glslang::GlslangToSpv(*im, module, &logger, &options);
                r.out += logger.getAllMessages();
                r.modules.push_back(std::move(module));
            }
        }
    }
    program.reset();
    shaders.clear();
    r.status = compile_failed ? 2 : link_failed ? 3 : 0;
    return r;
}

constexpr size_t kStackBytes = size_t(512) << 20;

struct Job {
    const std::vector<Unit>* units;
    int client, client_version, target_version, reflect;
    bool want_spirv;
    CompileResult result;
    std::string error;
};

void* run_job(void* arg) {
    Job* j = static_cast<Job*>(arg);
    try {
        j->result = compile_units(*j->units, j->client, j->client_version, j->target_version,
                                  j->reflect, j->want_spirv);
    } catch (const std::exception& e) {
        j->error = std::string("glslang failed: ") + e.what();
    } catch (...) {
        j->error = "glslang failed with an unknown C++ exception";
    }
    return nullptr;
}

// Stack a compile may use per character of its texts: 113 bytes measured for the deepest
// text glslang 12 takes (a chain of binary operators, `x+x+...`: one level per two
// characters, 227 bytes a level), doubled; and what a compile needs besides.
constexpr size_t kStackPerChar = 256;
constexpr size_t kStackBase = size_t(1) << 20;

// What is left of this thread's stack below here; 0 when it cannot be told. The bounds
// are asked once per thread (for the main thread glibc reads /proc/self/maps for them).
size_t stack_left() {
    thread_local char* low = nullptr;
    thread_local bool asked = false;
    if (!asked) {
        asked = true;
        pthread_attr_t attr;
        if (pthread_getattr_np(pthread_self(), &attr) == 0) {
            void* addr = nullptr;
            size_t size = 0;
            if (pthread_attr_getstack(&attr, &addr, &size) == 0) low = static_cast<char*>(addr);
            pthread_attr_destroy(&attr);
        }
    }
    char here;
    return low != nullptr && &here > low ? size_t(&here - low) : 0;
}

// compile_units where its stack cannot run out (see the top of this file): on the calling
// thread when what is left of its stack is enough for the texts, as for any text fxc
// generates (at most a few KiB); else on a thread with a kStackBytes stack.
void run_on_big_stack(Job* job) {
    size_t chars = 0;
    for (const Unit& u : *job->units) chars += u.text.size();
    if (kStackBase + chars * kStackPerChar < stack_left()) {
        run_job(job);
        return;
    }
    pthread_attr_t attr;
    pthread_t thread;
    bool started = false;
    if (pthread_attr_init(&attr) == 0) {
        started = pthread_attr_setstacksize(&attr, kStackBytes) == 0 &&
                  pthread_create(&thread, &attr, run_job, job) == 0;
        pthread_attr_destroy(&attr);
    }
    if (started)
        pthread_join(thread, nullptr);
    else
        job->error = "glslang: could not start a compile thread (out of memory?)";
}

bool stage_of(const char* s, EShLanguage* out) {
    std::string v(s);
    if (v == "vert") *out = EShLangVertex;
    else if (v == "frag") *out = EShLangFragment;
    else return false;
    return true;
}

PyObject* py_compile(PyObject*, PyObject* args) {
    PyObject* seq;
    int client, client_version, target_version, reflect, want_spirv;
    if (!PyArg_ParseTuple(args, "Oiiiip", &seq, &client, &client_version, &target_version,
                          &reflect, &want_spirv))
        return nullptr;
    PyObject* fast = PySequence_Fast(seq, "units must be a sequence of (name, stage, text)");
    if (fast == nullptr) return nullptr;
    std::vector<Unit> units;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(fast);
    for (Py_ssize_t i = 0; i < n; ++i) {
        const char *name, *stage, *text;
        Py_ssize_t len;
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(fast, i), "sss#", &name, &stage, &text,
                              &len)) {
            Py_DECREF(fast);
            return nullptr;
        }
        Unit u;
        if (!stage_of(stage, &u.stage)) {
            Py_DECREF(fast);
            PyErr_Format(PyExc_ValueError, "stage must be 'vert' or 'frag', not %R",
                         PySequence_Fast_GET_ITEM(fast, i));
            return nullptr;
        }
        u.name = name;
        u.text.assign(text, (size_t)len);
        units.push_back(std::move(u));
    }
    Py_DECREF(fast);

    Job job{&units, client, client_version, target_version, reflect, want_spirv != 0, {}, {}};
    Py_BEGIN_ALLOW_THREADS
    run_on_big_stack(&job);
    Py_END_ALLOW_THREADS
    if (!job.error.empty()) {
        PyErr_SetString(PyExc_RuntimeError, job.error.c_str());
        return nullptr;
    }
    CompileResult& r = job.result;
    PyObject* mods = PyTuple_New((Py_ssize_t)r.modules.size());
    if (mods == nullptr) return nullptr;
    for (size_t i = 0; i < r.modules.size(); ++i) {
        PyObject* b = PyBytes_FromStringAndSize((const char*)r.modules[i].data(),
                                                (Py_ssize_t)(r.modules[i].size() * 4));
        if (b == nullptr) {
            Py_DECREF(mods);
            return nullptr;
        }
        PyTuple_SET_ITEM(mods, (Py_ssize_t)i, b);
    }
    PyObject* out = PyUnicode_DecodeUTF8(r.out.data(), (Py_ssize_t)r.out.size(), "replace");
    if (out == nullptr) {
        Py_DECREF(mods);
        return nullptr;
    }
    return Py_BuildValue("iNN", r.status, out, mods);
}

// A module as words; false (and a Python error) when its size is not a multiple of 4.
bool words_of(Py_buffer* view, std::vector<uint32_t>* words) {
    if (view->len % 4 != 0) {
        PyErr_SetString(PyExc_ValueError, "a SPIR-V module's size is a multiple of 4");
        return false;
    }
    words->resize((size_t)view->len / 4);
    if (view->len) std::memcpy(words->data(), view->buf, (size_t)view->len);
    return true;
}

PyObject* py_validate(PyObject*, PyObject* args) {
    Py_buffer view;
    const char* env_name;
    if (!PyArg_ParseTuple(args, "y*s", &view, &env_name)) return nullptr;
    spv_target_env env;
    if (!spvParseTargetEnv(env_name, &env)) {
        PyBuffer_Release(&view);
        PyErr_Format(PyExc_ValueError, "unknown SPIR-V target environment %s", env_name);
        return nullptr;
    }
    std::vector<uint32_t> words;
    bool sized = words_of(&view, &words);
    PyBuffer_Release(&view);
    if (!sized) return nullptr;
    std::string out, err;
    bool ok = false;
    Py_BEGIN_ALLOW_THREADS
    spvtools::SpirvTools tools(env);
    // First without friendly names: the validator then skips building the table of a
    // name for every id (a pass over the module of its own, a tenth of validating one
    // of fxc's), which only its messages use. A module it says anything about (invalid,
    // or a warning) is validated again as spirv-val does, for its messages word for word.
    bool said = false;
    tools.SetMessageConsumer([&said](spv_message_level_t, const char*, const spv_position_t&,
                                     const char*) { said = true; });
    spvtools::ValidatorOptions quick;
    quick.SetFriendlyNames(false);
    ok = tools.Validate(words.data(), words.size(), quick);
    if (!ok || said) {
        // spvtools::utils::CLIMessageConsumer: errors to stderr, the rest to stdout
        tools.SetMessageConsumer([&out, &err](spv_message_level_t level, const char*,
                                              const spv_position_t& pos, const char* m) {
            std::string line = ": line " + std::to_string(pos.index) + ": " + m + "\n";
            switch (level) {
                case SPV_MSG_FATAL:
                case SPV_MSG_INTERNAL_ERROR:
                case SPV_MSG_ERROR: err += "error" + line; break;
                case SPV_MSG_WARNING: out += "warning" + line; break;
                case SPV_MSG_INFO: out += "info" + line; break;
                default: break;
            }
        });
        spvtools::ValidatorOptions options;
        ok = tools.Validate(words.data(), words.size(), options);
    }
    Py_END_ALLOW_THREADS
    out += err;
    PyObject* text = PyUnicode_DecodeUTF8(out.data(), (Py_ssize_t)out.size(), "replace");
    if (text == nullptr) return nullptr;
    return Py_BuildValue("ON", ok ? Py_True : Py_False, text);
}

PyMethodDef methods[] = {
    {"compile", py_compile, METH_VARARGS,
     "compile(units, client, client_version, target_version, reflect, spirv) -> "
     "(status, stdout, modules): glslangValidator -l in process"},
    {"validate", py_validate, METH_VARARGS,
     "validate(module, env) -> (ok, output): spirv-val --target-env ENV in process"},
    {nullptr, nullptr, 0, nullptr},
};

PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "fxc._glslang",
    "glslang 12 and SPIRV-Tools in process (built by make setup from native/glslang_ext.cpp)",
    -1, methods, nullptr, nullptr, nullptr, nullptr,
};

}  // namespace

PyMODINIT_FUNC PyInit__glslang(void) {
    if (!glslang::InitializeProcess()) {
        PyErr_SetString(PyExc_ImportError, "glslang::InitializeProcess failed");
        return nullptr;
    }
    PyObject* m = PyModule_Create(&module);
    if (m == nullptr) return nullptr;
    if (PyModule_AddObject(m, "GLSLANG_VERSION", Py_BuildValue("(iii)", GLSLANG_VERSION_MAJOR, GLSLANG_VERSION_MINOR, GLSLANG_VERSION_PATCH)) < 0 ||
        PyModule_AddStringConstant(m, "SPIRV_TOOLS_VERSION", spvSoftwareVersionString()) < 0) {
        Py_DECREF(m);
        return nullptr;
    }
    return m;
}
