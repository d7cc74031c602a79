"""Vulkan 1.0 through the `vulkan` package on Mesa lavapipe: backend `vulkan`.

What it builds, once per run and reused across materials:

- an instance (API 1.0). When `VK_INSTANCE_LAYERS` names `VK_LAYER_KHRONOS_validation`
  (or `validate=True`), `VK_EXT_debug_utils` is enabled and a messenger, also chained into
  instance creation so that messages of vkCreateInstance are caught, collects every
  warning and error message; each frame returns them as FXC212 diagnostics (errors; the
  layer's performance warnings, such as a hand-written vertex shader output the fragment
  shader never reads, are warnings), so a caller sees them and tests can assert there are
  none;
- the physical device (lavapipe, "llvmpipe" in its name, preferred) and a device whose
  features are what the frames asked for: `dualSrcBlend` when a pass's `requires` (the
  manifest) names it, `samplerAnisotropy` likewise. A later frame that needs a feature the
  device lacks rebuilds the device with the union;
- per frame size: an R8G8B8A8_UNORM colour image and a D32_SFLOAT depth image, a render
  pass (colour LOAD, because the background is copied in before it; depth CLEAR 1.0), a
  framebuffer and a host-visible staging buffer for the background and the readback;
- per program and state: shader modules from the `vulkan` target's SPIR-V, descriptor set
  layouts from the manifest's blocks (std140 uniform buffers) and samplers (combined image
  samplers) at their sets and bindings, and a graphics pipeline with the manifest's blend,
  depth and raster state (`vk` create-info fields); blend constants, viewport and scissor
  are dynamic state, so materials that differ only in a constant colour share a pipeline;
- textures uploaded once (all mip levels, from `fxc.render.textures`), samplers cached by
  their create-info fields.

The projection the engine feeds is Vulkan's (y down, z in [0, 1], see
`fxc.render.scene`), so the framebuffer is top-down and the manifest's counter-clockwise
front face means what it means on OpenGL.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

from ..diagnostics import make
from ..model import Diagnostic
from .engine import BackendError, BackendUnavailable, Frame, PreparedPass, SamplerFeed

PACKAGE = "mesa-vulkan-drivers (and libvulkan1)"
VALIDATION_LAYER = "VK_LAYER_KHRONOS_validation"
FEATURES = ("dualSrcBlend", "samplerAnisotropy")
COLOR_FORMAT_NAME = "VK_FORMAT_R8G8B8A8_UNORM"
_UINT64_MAX = 0xFFFFFFFFFFFFFFFF
_UNIFORM_ARENA = 1 << 16
_MAX_SETS = 8


def validation_requested() -> bool:
    layers = os.environ.get("VK_INSTANCE_LAYERS", "")
    return VALIDATION_LAYER in layers.replace(";", ":").split(":")


class VulkanRenderer:
    name = "vulkan"

    def __init__(self, validate: bool | None = None) -> None:
        try:
            import vulkan as vk
        except Exception as exc:  # the package loads libvulkan.so.1 at import
            raise BackendUnavailable(f"the vulkan package cannot load libvulkan ({exc})",
                                     "libvulkan1") from None
        self.vk = vk
        self.validate = validation_requested() if validate is None else validate
        self.messages: list[tuple[str, str]] = []  # (severity, text)
        self._device = None
        self._features: frozenset[str] = frozenset()
        try:
            self._make_instance()
            self._pick_physical_device()
        except BackendUnavailable:
            raise
        except Exception as exc:
            raise BackendUnavailable(f"cannot create a Vulkan instance ({exc})",
                                     PACKAGE) from None

    # ------------------------------------------------------------------ instance

    def _on_message(self, severity, types, data, user) -> int:
        vk = self.vk
        if types == vk.VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT and \
                severity < vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT:
            return vk.VK_FALSE  # the loader's notes ("env var VK_INSTANCE_LAYERS defined ...")
        try:
            text = vk.ffi.string(data.pMessage).decode("utf-8", "replace")
        except Exception:
            text = str(data)
        perf = types == vk.VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT
        self.messages.append(("warning" if perf else "error", text))
        return vk.VK_FALSE

    def _messenger_info(self):
        vk = self.vk
        return vk.VkDebugUtilsMessengerCreateInfoEXT(
            messageSeverity=vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT
            | vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT,
            messageType=vk.VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT
            | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT
            | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT,
            pfnUserCallback=self._on_message)

    def _make_instance(self) -> None:
        vk = self.vk
        app = vk.VkApplicationInfo(pApplicationName="fxc preview", applicationVersion=1,
                                   pEngineName="fxc", engineVersion=1,
                                   apiVersion=vk.VK_MAKE_VERSION(1, 0, 0))
        layers, exts, chain = [], [], None
        if self.validate:
            have_layers = {p.layerName for p in vk.vkEnumerateInstanceLayerProperties()}
            if VALIDATION_LAYER not in have_layers:
                raise BackendUnavailable("the Khronos validation layer is not installed",
                                         "vulkan-validationlayers")
            have_exts = {p.extensionName
                         for p in vk.vkEnumerateInstanceExtensionProperties(None)}
            if "VK_EXT_debug_utils" not in have_exts:
                raise BackendUnavailable("VK_EXT_debug_utils is not available",
                                         "vulkan-validationlayers")
            layers, exts = [VALIDATION_LAYER], ["VK_EXT_debug_utils"]
            chain = self._messenger_info()
        info = vk.VkInstanceCreateInfo(
            pNext=chain, pApplicationInfo=app, enabledLayerCount=len(layers),
            ppEnabledLayerNames=layers or None, enabledExtensionCount=len(exts),
            ppEnabledExtensionNames=exts or None)
        self.instance = vk.vkCreateInstance(info, None)
        self._messenger = None
        if self.validate:
            create = vk.vkGetInstanceProcAddr(self.instance, "vkCreateDebugUtilsMessengerEXT")
            self._destroy_messenger = vk.vkGetInstanceProcAddr(
                self.instance, "vkDestroyDebugUtilsMessengerEXT")
            self._messenger = create(self.instance, self._messenger_info(), None)

    def _pick_physical_device(self) -> None:
        vk = self.vk
        devices = vk.vkEnumeratePhysicalDevices(self.instance)
        if not devices:
            raise BackendUnavailable("no Vulkan device (lavapipe is in mesa-vulkan-drivers)",
                                     PACKAGE)
        named = [(vk.vkGetPhysicalDeviceProperties(d), d) for d in devices]
        named.sort(key=lambda pd: "llvmpipe" not in pd[0].deviceName)
        props, self.physical = named[0]
        # Copy what is needed now: cffi structs returned by value do not outlive their owner.
        self.renderer_string = str(props.deviceName)
        v = int(props.apiVersion)
        self.context_kind = (f"Vulkan instance 1.0 on a device of API {v >> 22}.{(v >> 12) & 0x3FF}"
                             f"{', validation on' if self.validate else ''}")
        self._ubo_align = max(16, int(props.limits.minUniformBufferOffsetAlignment))
        self._max_anisotropy = float(props.limits.maxSamplerAnisotropy)
        features = vk.vkGetPhysicalDeviceFeatures(self.physical)
        self._supported = {f for f in FEATURES if getattr(features, f)}
        memory = vk.vkGetPhysicalDeviceMemoryProperties(self.physical)
        self._memory_flags = [int(memory.memoryTypes[i].propertyFlags)
                              for i in range(memory.memoryTypeCount)]
        families = vk.vkGetPhysicalDeviceQueueFamilyProperties(self.physical)
        graphics = [i for i, f in enumerate(families) if f.queueFlags & vk.VK_QUEUE_GRAPHICS_BIT]
        if not graphics:
            raise BackendUnavailable("the Vulkan device has no graphics queue", PACKAGE)
        self.family = graphics[0]

    # ------------------------------------------------------------------ device

    def _ensure_device(self, wanted: set[str], diags: list[Diagnostic], frame: Frame) -> None:
        vk = self.vk
        usable = {f for f in wanted if f in self._supported}
        for f in sorted(set(wanted) - usable):
            if f in FEATURES:
                diags.append(make("warning", "FXC214", f"vulkan: {frame.label}: device feature "
                                  f"{f} is not supported by {self.renderer_string}",
                                  file=frame.source))
        if self._device is not None and usable <= self._features:
            return
        features = frozenset(usable | self._features)
        if self._device is not None:
            self._destroy_device()
        enabled = vk.VkPhysicalDeviceFeatures(**{f: vk.VK_TRUE for f in features})
        queue = vk.VkDeviceQueueCreateInfo(queueFamilyIndex=self.family, queueCount=1,
                                           pQueuePriorities=[1.0])
        self._device = vk.vkCreateDevice(self.physical, vk.VkDeviceCreateInfo(
            queueCreateInfoCount=1, pQueueCreateInfos=[queue], pEnabledFeatures=enabled), None)
        self._features = features
        dev = self._device
        self.queue = vk.vkGetDeviceQueue(dev, self.family, 0)
        self.pool = vk.vkCreateCommandPool(dev, vk.VkCommandPoolCreateInfo(
            flags=vk.VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
            queueFamilyIndex=self.family), None)
        self.cmd = vk.vkAllocateCommandBuffers(dev, vk.VkCommandBufferAllocateInfo(
            commandPool=self.pool, level=vk.VK_COMMAND_BUFFER_LEVEL_PRIMARY,
            commandBufferCount=1))[0]
        self.fence = vk.vkCreateFence(dev, vk.VkFenceCreateInfo(), None)
        sizes = [vk.VkDescriptorPoolSize(type=vk.VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
                                         descriptorCount=64),
                 vk.VkDescriptorPoolSize(type=vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                         descriptorCount=64)]
        self.dpool = vk.vkCreateDescriptorPool(dev, vk.VkDescriptorPoolCreateInfo(
            maxSets=_MAX_SETS * 4, poolSizeCount=2, pPoolSizes=sizes), None)
        self.arena = self._buffer(_UNIFORM_ARENA, vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT)
        self._modules: dict[str, object] = {}
        self._pipelines: dict[tuple, tuple] = {}
        self._textures: dict[tuple[str, str], tuple] = {}
        self._samplers: dict[tuple, object] = {}
        self._vbufs: dict[bytes, tuple] = {}
        self._targets: dict[tuple[int, int], dict] = {}
        self._render_pass = None

    def _memory_type(self, bits: int, flags: int) -> int:
        for i, have in enumerate(self._memory_flags):
            if bits & (1 << i) and (have & flags) == flags:
                return i
        raise BackendError(f"no Vulkan memory type with flags 0x{flags:x}")

    def _buffer(self, size: int, usage: int) -> tuple:
        """(buffer, memory, mapping) of a host-visible, coherent, persistently mapped buffer."""
        vk, dev = self.vk, self._device
        buf = vk.vkCreateBuffer(dev, vk.VkBufferCreateInfo(
            size=size, usage=usage, sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE), None)
        req = vk.vkGetBufferMemoryRequirements(dev, buf)
        mem = vk.vkAllocateMemory(dev, vk.VkMemoryAllocateInfo(
            allocationSize=req.size, memoryTypeIndex=self._memory_type(
                req.memoryTypeBits, vk.VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT
                | vk.VK_MEMORY_PROPERTY_HOST_COHERENT_BIT)), None)
        vk.vkBindBufferMemory(dev, buf, mem, 0)
        mapping = vk.vkMapMemory(dev, mem, 0, size, 0)
        return buf, mem, mapping

    def _free_buffer(self, b: tuple) -> None:
        vk, dev = self.vk, self._device
        vk.vkUnmapMemory(dev, b[1])
        vk.vkDestroyBuffer(dev, b[0], None)
        vk.vkFreeMemory(dev, b[1], None)

    def _image(self, w: int, h: int, fmt: int, usage: int, levels: int = 1,
               cube: bool = False) -> tuple:
        vk, dev = self.vk, self._device
        layers = 6 if cube else 1
        img = vk.vkCreateImage(dev, vk.VkImageCreateInfo(
            flags=vk.VK_IMAGE_CREATE_CUBE_COMPATIBLE_BIT if cube else 0,
            imageType=vk.VK_IMAGE_TYPE_2D, format=fmt,
            extent=vk.VkExtent3D(width=w, height=h, depth=1), mipLevels=levels,
            arrayLayers=layers,
            samples=vk.VK_SAMPLE_COUNT_1_BIT, tiling=vk.VK_IMAGE_TILING_OPTIMAL, usage=usage,
            sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE,
            initialLayout=vk.VK_IMAGE_LAYOUT_UNDEFINED), None)
        req = vk.vkGetImageMemoryRequirements(dev, img)
        mem = vk.vkAllocateMemory(dev, vk.VkMemoryAllocateInfo(
            allocationSize=req.size, memoryTypeIndex=self._memory_type(
                req.memoryTypeBits, vk.VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT)), None)
        vk.vkBindImageMemory(dev, img, mem, 0)
        aspect = vk.VK_IMAGE_ASPECT_DEPTH_BIT if fmt == vk.VK_FORMAT_D32_SFLOAT \
            else vk.VK_IMAGE_ASPECT_COLOR_BIT
        view = vk.vkCreateImageView(dev, vk.VkImageViewCreateInfo(
            image=img, viewType=vk.VK_IMAGE_VIEW_TYPE_CUBE if cube else vk.VK_IMAGE_VIEW_TYPE_2D,
            format=fmt, subresourceRange=self._range(aspect, levels, layers)), None)
        return img, mem, view

    def _range(self, aspect: int, levels: int = 1, layers: int = 1):
        return self.vk.VkImageSubresourceRange(aspectMask=aspect, baseMipLevel=0,
                                               levelCount=levels, baseArrayLayer=0,
                                               layerCount=layers)

    def _barrier(self, cmd, image, old: int, new: int, src_access: int, dst_access: int,
                 src_stage: int, dst_stage: int, levels: int = 1, layers: int = 1) -> None:
        vk = self.vk
        barrier = vk.VkImageMemoryBarrier(
            srcAccessMask=src_access, dstAccessMask=dst_access, oldLayout=old, newLayout=new,
            srcQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
            dstQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED, image=image,
            subresourceRange=self._range(vk.VK_IMAGE_ASPECT_COLOR_BIT, levels, layers))
        vk.vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, None, 0, None, 1, [barrier])

    def _submit(self) -> None:
        vk = self.vk
        vk.vkQueueSubmit(self.queue, 1, [vk.VkSubmitInfo(commandBufferCount=1,
                                                         pCommandBuffers=[self.cmd])],
                         self.fence)
        vk.vkWaitForFences(self._device, 1, [self.fence], vk.VK_TRUE, _UINT64_MAX)
        vk.vkResetFences(self._device, 1, [self.fence])

    def _begin(self) -> None:
        vk = self.vk
        vk.vkResetCommandBuffer(self.cmd, 0)
        vk.vkBeginCommandBuffer(self.cmd, vk.VkCommandBufferBeginInfo(
            flags=vk.VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT))

    # ------------------------------------------------------------------ targets

    def _pass_object(self):
        vk = self.vk
        if self._render_pass is None:
            color = vk.VkAttachmentDescription(
                format=vk.VK_FORMAT_R8G8B8A8_UNORM, samples=vk.VK_SAMPLE_COUNT_1_BIT,
                loadOp=vk.VK_ATTACHMENT_LOAD_OP_LOAD, storeOp=vk.VK_ATTACHMENT_STORE_OP_STORE,
                stencilLoadOp=vk.VK_ATTACHMENT_LOAD_OP_DONT_CARE,
                stencilStoreOp=vk.VK_ATTACHMENT_STORE_OP_DONT_CARE,
                initialLayout=vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                finalLayout=vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL)
            depth = vk.VkAttachmentDescription(
                format=vk.VK_FORMAT_D32_SFLOAT, samples=vk.VK_SAMPLE_COUNT_1_BIT,
                loadOp=vk.VK_ATTACHMENT_LOAD_OP_CLEAR, storeOp=vk.VK_ATTACHMENT_STORE_OP_DONT_CARE,
                stencilLoadOp=vk.VK_ATTACHMENT_LOAD_OP_DONT_CARE,
                stencilStoreOp=vk.VK_ATTACHMENT_STORE_OP_DONT_CARE,
                initialLayout=vk.VK_IMAGE_LAYOUT_UNDEFINED,
                finalLayout=vk.VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL)
            subpass = vk.VkSubpassDescription(
                pipelineBindPoint=vk.VK_PIPELINE_BIND_POINT_GRAPHICS, colorAttachmentCount=1,
                pColorAttachments=[vk.VkAttachmentReference(
                    attachment=0, layout=vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL)],
                pDepthStencilAttachment=vk.VkAttachmentReference(
                    attachment=1, layout=vk.VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL))
            color_access = (vk.VK_ACCESS_COLOR_ATTACHMENT_READ_BIT
                            | vk.VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT)
            deps = [  # the background copy before, the readback copy after
                vk.VkSubpassDependency(
                    srcSubpass=vk.VK_SUBPASS_EXTERNAL, dstSubpass=0,
                    srcStageMask=vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                    dstStageMask=vk.VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT
                    | vk.VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT,
                    srcAccessMask=vk.VK_ACCESS_TRANSFER_WRITE_BIT,
                    dstAccessMask=color_access
                    | vk.VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT),
                vk.VkSubpassDependency(
                    srcSubpass=0, dstSubpass=vk.VK_SUBPASS_EXTERNAL,
                    srcStageMask=vk.VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
                    dstStageMask=vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                    srcAccessMask=vk.VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
                    dstAccessMask=vk.VK_ACCESS_TRANSFER_READ_BIT),
            ]
            self._render_pass = vk.vkCreateRenderPass(self._device, vk.VkRenderPassCreateInfo(
                attachmentCount=2, pAttachments=[color, depth], subpassCount=1,
                pSubpasses=[subpass], dependencyCount=len(deps), pDependencies=deps), None)
        return self._render_pass

    def _target(self, w: int, h: int) -> dict:
        vk = self.vk
        t = self._targets.get((w, h))
        if t is None:
            color = self._image(w, h, vk.VK_FORMAT_R8G8B8A8_UNORM,
                                vk.VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT
                                | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
                                | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT)
            depth = self._image(w, h, vk.VK_FORMAT_D32_SFLOAT,
                                vk.VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT)
            fb = vk.vkCreateFramebuffer(self._device, vk.VkFramebufferCreateInfo(
                renderPass=self._pass_object(), attachmentCount=2,
                pAttachments=[color[2], depth[2]], width=w, height=h, layers=1), None)
            staging = self._buffer(w * h * 4, vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT
                                   | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT)
            t = {"color": color, "depth": depth, "fb": fb, "staging": staging}
            self._targets[(w, h)] = t
        return t

    # ------------------------------------------------------------------ resources

    def _module(self, spirv: bytes):
        vk = self.vk
        key = hashlib.sha256(spirv).hexdigest()
        mod = self._modules.get(key)
        if mod is None:
            mod = vk.vkCreateShaderModule(self._device, vk.VkShaderModuleCreateInfo(
                codeSize=len(spirv), pCode=spirv), None)
            self._modules[key] = mod
        return mod

    def _vertex_buffer(self, data: np.ndarray, usage: int):
        raw = np.ascontiguousarray(data).tobytes()
        key = bytes(str(data.dtype), "ascii") + raw
        b = self._vbufs.get(key)
        if b is None:
            b = self._buffer(max(4, len(raw)), usage)
            b[2][0:len(raw)] = raw
            self._vbufs[key] = b
        return b[0]

    def _texture(self, tex, cube: bool = False) -> tuple:
        vk = self.vk
        key = ("cube" if cube else "2d", tex.key)
        t = self._textures.get(key)
        if t is not None:
            return t
        levels, layers = len(tex.levels), 6 if cube else 1
        img = self._image(tex.width, tex.height, vk.VK_FORMAT_R8G8B8A8_UNORM,
                          vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT | vk.VK_IMAGE_USAGE_SAMPLED_BIT,
                          levels, cube)
        total = sum(len(d) for d in tex.levels)
        staging = self._buffer(max(4, total), vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT)
        regions, offset = [], 0
        for level, ((w, h), data) in enumerate(zip(tex.sizes, tex.levels)):
            staging[2][offset:offset + len(data)] = data
            regions.append(vk.VkBufferImageCopy(  # every face reads the same texels
                bufferOffset=offset, bufferRowLength=0, bufferImageHeight=0,
                imageSubresource=vk.VkImageSubresourceLayers(
                    aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT, mipLevel=level, baseArrayLayer=0,
                    layerCount=1),
                imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
                imageExtent=vk.VkExtent3D(width=w, height=h, depth=1)))
            for layer in range(1, layers):
                regions.append(vk.VkBufferImageCopy(
                    bufferOffset=offset, bufferRowLength=0, bufferImageHeight=0,
                    imageSubresource=vk.VkImageSubresourceLayers(
                        aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT, mipLevel=level,
                        baseArrayLayer=layer, layerCount=1),
                    imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
                    imageExtent=vk.VkExtent3D(width=w, height=h, depth=1)))
            offset += len(data)
        self._begin()
        self._barrier(self.cmd, img[0], vk.VK_IMAGE_LAYOUT_UNDEFINED,
                      vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 0, vk.VK_ACCESS_TRANSFER_WRITE_BIT,
                      vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                      levels, layers)
        vk.vkCmdCopyBufferToImage(self.cmd, staging[0], img[0],
                                  vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, len(regions), regions)
        self._barrier(self.cmd, img[0], vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                      vk.VK_ACCESS_TRANSFER_WRITE_BIT, vk.VK_ACCESS_SHADER_READ_BIT,
                      vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                      vk.VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, levels, layers)
        vk.vkEndCommandBuffer(self.cmd)
        self._submit()
        self._free_buffer(staging)
        self._textures[key] = img
        return img

    def _sampler(self, s: SamplerFeed, diags: list[Diagnostic], frame: Frame):
        vk = self.vk
        st = s.states
        fields = {
            "magFilter": st.get("magFilter", "VK_FILTER_LINEAR"),
            "minFilter": st.get("minFilter", "VK_FILTER_LINEAR"),
            "mipmapMode": st.get("mipmapMode", "VK_SAMPLER_MIPMAP_MODE_LINEAR"),
            "addressModeU": st.get("addressModeU", "VK_SAMPLER_ADDRESS_MODE_REPEAT"),
            "addressModeV": st.get("addressModeV", "VK_SAMPLER_ADDRESS_MODE_REPEAT"),
            "addressModeW": st.get("addressModeW", "VK_SAMPLER_ADDRESS_MODE_REPEAT"),
            "borderColor": st.get("borderColor", "VK_BORDER_COLOR_FLOAT_TRANSPARENT_BLACK"),
        }
        values = {k: _vk_enum(vk, v) for k, v in fields.items()}
        max_lod = st.get("maxLod", "VK_LOD_CLAMP_NONE")
        values["maxLod"] = float(vk.VK_LOD_CLAMP_NONE if max_lod == "VK_LOD_CLAMP_NONE"
                                 else max_lod)
        values["minLod"] = float(st.get("minLod", 0.0))
        values["mipLodBias"] = float(st.get("mipLodBias", 0.0))
        aniso = bool(st.get("anisotropyEnable", False))
        if aniso and "samplerAnisotropy" not in self._features:
            aniso = False
        values["anisotropyEnable"] = vk.VK_TRUE if aniso else vk.VK_FALSE
        values["maxAnisotropy"] = min(float(st.get("maxAnisotropy", 1.0)),
                                      self._max_anisotropy) if aniso else 1.0
        key = tuple(sorted(values.items()))
        sampler = self._samplers.get(key)
        if sampler is None:
            sampler = vk.vkCreateSampler(self._device, vk.VkSamplerCreateInfo(
                compareOp=vk.VK_COMPARE_OP_ALWAYS, unnormalizedCoordinates=vk.VK_FALSE,
                **values), None)
            self._samplers[key] = sampler
        return sampler

    def _pipeline(self, p: PreparedPass) -> tuple:
        """(pipeline, layout, set layouts by set number) for a pass; cached."""
        vk = self.vk
        b, d, r = p.blend, p.depth, p.raster
        key = (p.program_key, tuple((a.location, a.data.shape[1]) for a in p.attributes),
               tuple((x.set, x.binding) for x in p.blocks),
               tuple((x.set, x.binding) for x in p.samplers),
               _freeze(b.vk) if b.vk else (b.enable, b.src_color, b.dst_color, b.src_alpha,
                                            b.dst_alpha, b.op, b.op_alpha),
               b.color_mask, tuple(s.kind for s in p.samplers),
               _freeze(d.vk) if d.vk else (d.test_enable, d.func, d.write_enable),
               _freeze(r.vk) if r.vk else (r.cull_enable, r.cull_face, r.front_face))
        hit = self._pipelines.get(key)
        if hit is not None:
            return hit
        if p.vertex_spirv is None or p.fragment_spirv is None:
            raise BackendError("the pass has no SPIR-V in the compile output")
        stages_all = vk.VK_SHADER_STAGE_VERTEX_BIT | vk.VK_SHADER_STAGE_FRAGMENT_BIT
        by_set: dict[int, list] = {}
        for blk in p.blocks:
            by_set.setdefault(blk.set or 0, []).append(vk.VkDescriptorSetLayoutBinding(
                binding=blk.binding or 0, descriptorType=vk.VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
                descriptorCount=1, stageFlags=stages_all))
        for s in p.samplers:
            by_set.setdefault(s.set or 0, []).append(vk.VkDescriptorSetLayoutBinding(
                binding=s.binding or 0,
                descriptorType=vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                descriptorCount=1, stageFlags=stages_all))
        count = (max(by_set) + 1) if by_set else 0
        if count > _MAX_SETS:
            raise BackendError(f"the pass uses descriptor set {count - 1}; at most "
                               f"{_MAX_SETS - 1} supported")
        set_layouts = []
        for i in range(count):
            bindings = by_set.get(i, [])
            set_layouts.append(vk.vkCreateDescriptorSetLayout(
                self._device, vk.VkDescriptorSetLayoutCreateInfo(
                    bindingCount=len(bindings), pBindings=bindings or None), None))
        layout = vk.vkCreatePipelineLayout(self._device, vk.VkPipelineLayoutCreateInfo(
            setLayoutCount=len(set_layouts), pSetLayouts=set_layouts or None), None)
        stages = [
            vk.VkPipelineShaderStageCreateInfo(stage=vk.VK_SHADER_STAGE_VERTEX_BIT,
                                               module=self._module(p.vertex_spirv),
                                               pName="main"),
            vk.VkPipelineShaderStageCreateInfo(stage=vk.VK_SHADER_STAGE_FRAGMENT_BIT,
                                               module=self._module(p.fragment_spirv),
                                               pName="main"),
        ]
        fmt = {1: vk.VK_FORMAT_R32_SFLOAT, 2: vk.VK_FORMAT_R32G32_SFLOAT,
               3: vk.VK_FORMAT_R32G32B32_SFLOAT, 4: vk.VK_FORMAT_R32G32B32A32_SFLOAT}
        vbind = [vk.VkVertexInputBindingDescription(binding=i, stride=a.data.shape[1] * 4,
                                                    inputRate=vk.VK_VERTEX_INPUT_RATE_VERTEX)
                 for i, a in enumerate(p.attributes)]
        vattr = [vk.VkVertexInputAttributeDescription(location=a.location, binding=i,
                                                      format=fmt[a.data.shape[1]], offset=0)
                 for i, a in enumerate(p.attributes)]
        vertex_input = vk.VkPipelineVertexInputStateCreateInfo(
            vertexBindingDescriptionCount=len(vbind), pVertexBindingDescriptions=vbind or None,
            vertexAttributeDescriptionCount=len(vattr),
            pVertexAttributeDescriptions=vattr or None)
        assembly = vk.VkPipelineInputAssemblyStateCreateInfo(
            topology=vk.VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST, primitiveRestartEnable=vk.VK_FALSE)
        viewport = vk.VkPipelineViewportStateCreateInfo(viewportCount=1, scissorCount=1)
        rv = r.vk or {}
        raster = vk.VkPipelineRasterizationStateCreateInfo(
            polygonMode=vk.VK_POLYGON_MODE_FILL, lineWidth=1.0,
            cullMode=_vk_enum(vk, rv.get("cullMode", "VK_CULL_MODE_BACK_BIT")),
            frontFace=_vk_enum(vk, rv.get("frontFace", "VK_FRONT_FACE_COUNTER_CLOCKWISE")))
        multisample = vk.VkPipelineMultisampleStateCreateInfo(
            rasterizationSamples=vk.VK_SAMPLE_COUNT_1_BIT)
        dv = d.vk or {}
        depth = vk.VkPipelineDepthStencilStateCreateInfo(
            depthTestEnable=vk.VK_TRUE if dv.get("depthTestEnable", True) else vk.VK_FALSE,
            depthWriteEnable=vk.VK_TRUE if dv.get("depthWriteEnable", True) else vk.VK_FALSE,
            depthCompareOp=_vk_enum(vk, dv.get("depthCompareOp", "VK_COMPARE_OP_LESS")),
            minDepthBounds=0.0, maxDepthBounds=1.0)
        bv = b.vk or {}
        attachment = vk.VkPipelineColorBlendAttachmentState(
            blendEnable=vk.VK_TRUE if bv.get("blendEnable", False) else vk.VK_FALSE,
            srcColorBlendFactor=_vk_enum(vk, bv.get("srcColorBlendFactor",
                                                    "VK_BLEND_FACTOR_ONE")),
            dstColorBlendFactor=_vk_enum(vk, bv.get("dstColorBlendFactor",
                                                    "VK_BLEND_FACTOR_ZERO")),
            colorBlendOp=_vk_enum(vk, bv.get("colorBlendOp", "VK_BLEND_OP_ADD")),
            srcAlphaBlendFactor=_vk_enum(vk, bv.get("srcAlphaBlendFactor",
                                                    "VK_BLEND_FACTOR_ONE")),
            dstAlphaBlendFactor=_vk_enum(vk, bv.get("dstAlphaBlendFactor",
                                                    "VK_BLEND_FACTOR_ZERO")),
            alphaBlendOp=_vk_enum(vk, bv.get("alphaBlendOp", "VK_BLEND_OP_ADD")),
            colorWriteMask=_write_mask(vk, bv.get("colorWriteMask"), b.color_mask))
        blend = vk.VkPipelineColorBlendStateCreateInfo(
            logicOpEnable=vk.VK_FALSE, attachmentCount=1, pAttachments=[attachment],
            blendConstants=[0.0, 0.0, 0.0, 0.0])
        dynamic = vk.VkPipelineDynamicStateCreateInfo(
            dynamicStateCount=3, pDynamicStates=[vk.VK_DYNAMIC_STATE_VIEWPORT,
                                                 vk.VK_DYNAMIC_STATE_SCISSOR,
                                                 vk.VK_DYNAMIC_STATE_BLEND_CONSTANTS])
        info = vk.VkGraphicsPipelineCreateInfo(
            stageCount=2, pStages=stages, pVertexInputState=vertex_input,
            pInputAssemblyState=assembly, pViewportState=viewport,
            pRasterizationState=raster, pMultisampleState=multisample,
            pDepthStencilState=depth, pColorBlendState=blend, pDynamicState=dynamic,
            layout=layout, renderPass=self._pass_object(), subpass=0)
        pipeline = vk.vkCreateGraphicsPipelines(self._device, None, 1, [info], None)[0]
        hit = (pipeline, layout, set_layouts)
        self._pipelines[key] = hit
        return hit

    # ------------------------------------------------------------------ frame

    def render(self, frame: Frame) -> tuple[np.ndarray, list[Diagnostic]]:
        vk = self.vk
        diags: list[Diagnostic] = []
        wanted = {f for p in frame.passes for f in p.requires}
        try:
            self._ensure_device(wanted, diags, frame)
            image = self._render(frame, diags)
        except BackendError as exc:
            diags.append(make("error", "FXC211", f"vulkan: {frame.label}: {exc}",
                              file=frame.source))
            image = frame.background.copy()
        except vk.VkError as exc:
            diags.append(make("error", "FXC211", f"vulkan: {frame.label}: "
                              f"{type(exc).__name__}", file=frame.source))
            image = frame.background.copy()
        diags += self.drain_messages(frame)
        return image, diags

    def drain_messages(self, frame: Frame | None = None) -> list[Diagnostic]:
        out = []
        for severity, text in self.messages:
            where = f"{frame.label}: " if frame is not None and frame.label else ""
            out.append(make(severity, "FXC212", f"vulkan: {where}validation: {text}",
                            file=frame.source if frame is not None else None))
        self.messages.clear()
        return out

    def _render(self, frame: Frame, diags: list[Diagnostic]) -> np.ndarray:
        vk, dev = self.vk, self._device
        w, h = frame.width, frame.height
        t = self._target(w, h)
        staging = t["staging"]
        staging[2][0:w * h * 4] = np.ascontiguousarray(frame.background).tobytes()

        vk.vkResetDescriptorPool(dev, self.dpool, 0)
        draws = []
        arena_offset = 0
        for p in frame.passes:
            pipeline, layout, set_layouts = self._pipeline(p)
            sets = []
            if set_layouts:
                sets = list(vk.vkAllocateDescriptorSets(dev, vk.VkDescriptorSetAllocateInfo(
                    descriptorPool=self.dpool, descriptorSetCount=len(set_layouts),
                    pSetLayouts=set_layouts)))
            writes = []
            for blk in p.blocks:
                size = len(blk.data)
                if arena_offset + size > _UNIFORM_ARENA:
                    raise BackendError("uniform data exceeds the preview's uniform arena")
                self.arena[2][arena_offset:arena_offset + size] = blk.data
                writes.append(vk.VkWriteDescriptorSet(
                    dstSet=sets[blk.set or 0], dstBinding=blk.binding or 0, dstArrayElement=0,
                    descriptorCount=1, descriptorType=vk.VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
                    pBufferInfo=[vk.VkDescriptorBufferInfo(buffer=self.arena[0],
                                                           offset=arena_offset, range=size)]))
                arena_offset += (size + self._ubo_align - 1) // self._ubo_align * self._ubo_align
            for s in p.samplers:
                img = self._texture(s.texture, cube=s.kind == "cube")
                writes.append(vk.VkWriteDescriptorSet(
                    dstSet=sets[s.set or 0], dstBinding=s.binding or 0, dstArrayElement=0,
                    descriptorCount=1,
                    descriptorType=vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                    pImageInfo=[vk.VkDescriptorImageInfo(
                        sampler=self._sampler(s, diags, frame), imageView=img[2],
                        imageLayout=vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL)]))
            if writes:
                vk.vkUpdateDescriptorSets(dev, len(writes), writes, 0, None)
            vbufs = [self._vertex_buffer(a.data, vk.VK_BUFFER_USAGE_VERTEX_BUFFER_BIT)
                     for a in p.attributes]
            ibuf = self._vertex_buffer(p.indices, vk.VK_BUFFER_USAGE_INDEX_BUFFER_BIT)
            draws.append((p, pipeline, layout, sets, vbufs, ibuf))

        cmd = self.cmd
        self._begin()
        color_img = t["color"][0]
        self._barrier(cmd, color_img, vk.VK_IMAGE_LAYOUT_UNDEFINED,
                      vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 0, vk.VK_ACCESS_TRANSFER_WRITE_BIT,
                      vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, vk.VK_PIPELINE_STAGE_TRANSFER_BIT)
        region = vk.VkBufferImageCopy(
            bufferOffset=0, bufferRowLength=0, bufferImageHeight=0,
            imageSubresource=vk.VkImageSubresourceLayers(
                aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT, mipLevel=0, baseArrayLayer=0,
                layerCount=1),
            imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
            imageExtent=vk.VkExtent3D(width=w, height=h, depth=1))
        vk.vkCmdCopyBufferToImage(cmd, staging[0], color_img,
                                  vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, [region])
        self._barrier(cmd, color_img, vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                      vk.VK_ACCESS_TRANSFER_WRITE_BIT,
                      vk.VK_ACCESS_COLOR_ATTACHMENT_READ_BIT
                      | vk.VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
                      vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                      vk.VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT)
        clear = [vk.VkClearValue(color=vk.VkClearColorValue(float32=[0.0, 0.0, 0.0, 0.0])),
                 vk.VkClearValue(depthStencil=vk.VkClearDepthStencilValue(depth=1.0,
                                                                           stencil=0))]
        area = vk.VkRect2D(offset=vk.VkOffset2D(x=0, y=0),
                           extent=vk.VkExtent2D(width=w, height=h))
        vk.vkCmdBeginRenderPass(cmd, vk.VkRenderPassBeginInfo(
            renderPass=self._pass_object(), framebuffer=t["fb"], renderArea=area,
            clearValueCount=2, pClearValues=clear), vk.VK_SUBPASS_CONTENTS_INLINE)
        for p, pipeline, layout, sets, vbufs, ibuf in draws:
            vk.vkCmdBindPipeline(cmd, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline)
            vk.vkCmdSetViewport(cmd, 0, 1, [vk.VkViewport(x=0.0, y=0.0, width=float(w),
                                                          height=float(h), minDepth=0.0,
                                                          maxDepth=1.0)])
            vk.vkCmdSetScissor(cmd, 0, 1, [area])
            vk.vkCmdSetBlendConstants(cmd, list(p.blend.constant or (0.0, 0.0, 0.0, 0.0)))
            if sets:
                vk.vkCmdBindDescriptorSets(cmd, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 0,
                                           len(sets), sets, 0, None)
            if vbufs:
                vk.vkCmdBindVertexBuffers(cmd, 0, len(vbufs), vbufs, [0] * len(vbufs))
            vk.vkCmdBindIndexBuffer(cmd, ibuf, 0, vk.VK_INDEX_TYPE_UINT16)
            vk.vkCmdDrawIndexed(cmd, int(p.indices.size), 1, 0, 0, 0)
        vk.vkCmdEndRenderPass(cmd)
        # the staging buffer fed the background upload: its read must finish before the
        # readback writes it, and that write must be visible to the host
        self._buffer_barrier(cmd, staging[0], w * h * 4, vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                             vk.VK_ACCESS_TRANSFER_READ_BIT, vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                             vk.VK_ACCESS_TRANSFER_WRITE_BIT)
        vk.vkCmdCopyImageToBuffer(cmd, color_img, vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                  staging[0], 1, [region])
        self._buffer_barrier(cmd, staging[0], w * h * 4, vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                             vk.VK_ACCESS_TRANSFER_WRITE_BIT, vk.VK_PIPELINE_STAGE_HOST_BIT,
                             vk.VK_ACCESS_HOST_READ_BIT)
        vk.vkEndCommandBuffer(cmd)
        self._submit()
        data = bytes(staging[2][0:w * h * 4])
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 4).copy()

    def _buffer_barrier(self, cmd, buffer, size: int, src_stage: int, src_access: int,
                        dst_stage: int, dst_access: int) -> None:
        vk = self.vk
        vk.vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, None, 1, [
            vk.VkBufferMemoryBarrier(
                srcAccessMask=src_access, dstAccessMask=dst_access,
                srcQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
                dstQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED, buffer=buffer, offset=0,
                size=size)], 0, None)

    # ------------------------------------------------------------------ teardown

    def _destroy_device(self) -> None:
        vk, dev = self.vk, self._device
        if dev is None:
            return
        vk.vkDeviceWaitIdle(dev)
        for pipeline, layout, set_layouts in self._pipelines.values():
            vk.vkDestroyPipeline(dev, pipeline, None)
            vk.vkDestroyPipelineLayout(dev, layout, None)
            for sl in set_layouts:
                vk.vkDestroyDescriptorSetLayout(dev, sl, None)
        for mod in self._modules.values():
            vk.vkDestroyShaderModule(dev, mod, None)
        for sampler in self._samplers.values():
            vk.vkDestroySampler(dev, sampler, None)
        for img, mem, view in self._textures.values():
            vk.vkDestroyImageView(dev, view, None)
            vk.vkDestroyImage(dev, img, None)
            vk.vkFreeMemory(dev, mem, None)
        for b in self._vbufs.values():
            self._free_buffer(b)
        for t in self._targets.values():
            vk.vkDestroyFramebuffer(dev, t["fb"], None)
            for img, mem, view in (t["color"], t["depth"]):
                vk.vkDestroyImageView(dev, view, None)
                vk.vkDestroyImage(dev, img, None)
                vk.vkFreeMemory(dev, mem, None)
            self._free_buffer(t["staging"])
        if self._render_pass is not None:
            vk.vkDestroyRenderPass(dev, self._render_pass, None)
        self._free_buffer(self.arena)
        vk.vkDestroyDescriptorPool(dev, self.dpool, None)
        vk.vkDestroyFence(dev, self.fence, None)
        vk.vkDestroyCommandPool(dev, self.pool, None)
        vk.vkDestroyDevice(dev, None)
        self._device = None
        self._features = frozenset()

    def close(self) -> None:
        self._destroy_device()
        if self._messenger is not None:
            self._destroy_messenger(self.instance, self._messenger, None)
            self._messenger = None
        self.vk.vkDestroyInstance(self.instance, None)


def _vk_enum(vk, name) -> int:
    if isinstance(name, int):
        return name
    value = getattr(vk, str(name), None)
    if value is None:
        raise BackendError(f"unknown Vulkan enum {name}")
    return int(value)


def _write_mask(vk, spelled, mask: tuple[bool, bool, bool, bool]) -> int:
    """colorWriteMask from the manifest's "VK_COLOR_COMPONENT_R_BIT|..." or the GL mask."""
    if isinstance(spelled, int):
        return spelled
    if isinstance(spelled, str):
        return sum(_vk_enum(vk, part.strip()) for part in spelled.split("|") if part.strip())
    bits = (vk.VK_COLOR_COMPONENT_R_BIT, vk.VK_COLOR_COMPONENT_G_BIT,
            vk.VK_COLOR_COMPONENT_B_BIT, vk.VK_COLOR_COMPONENT_A_BIT)
    return sum(bit for bit, on in zip(bits, mask) if on)


def _freeze(d: dict) -> tuple:
    return tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in d.items()
                        if k != "blendConstants"))
