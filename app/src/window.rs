//! The window: winit's event loop, a wgpu surface, egui drawn into it. It redraws only when
//! something happened (input, a frame from the render worker, a timer the app asked for);
//! otherwise it sleeps in the event loop.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use geosketch_input::KindOverride;
use geosketch_platform::{Gpu, PointerHints};
use winit::application::ApplicationHandler;
use winit::event::{StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::window::{Window, WindowId};

use crate::shell::{App, Options};

/// Something happened off the UI thread (a frame is ready).
#[derive(Clone, Copy, Debug)]
struct Wake;

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Arc<Gpu>,
    egui: egui_winit::State,
    painter: egui_wgpu::Renderer,
    app: App,
    hints: PointerHints,
}

struct Shell {
    options: Option<Options>,
    size: [u32; 2],
    ui_scale: f32,
    proxy: EventLoopProxy<Wake>,
    running: Option<Running>,
    next_repaint: Option<Instant>,
    error: Option<anyhow::Error>,
}

/// Opens the window and runs until it is closed.
pub fn run(options: Options, size: [u32; 2], ui_scale: f32) -> anyhow::Result<()> {
    let event_loop = EventLoop::<Wake>::with_user_event().build().context(
        "no display to open a window on (on a machine without one, use the command line: `geosketch --help`)",
    )?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let mut shell = Shell {
        options: Some(options),
        size,
        ui_scale,
        proxy: event_loop.create_proxy(),
        running: None,
        next_repaint: None,
        error: None,
    };
    event_loop
        .run_app(&mut shell)
        .context("the window's event loop failed")?;
    match shell.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

fn surface_format(caps: &wgpu::SurfaceCapabilities) -> Option<wgpu::TextureFormat> {
    // egui blends in gamma space: prefer a format without sRGB conversion.
    caps.formats
        .iter()
        .copied()
        .find(|f| !f.is_srgb())
        .or_else(|| caps.formats.first().copied())
}

impl Shell {
    fn start(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<Running> {
        let attributes = Window::default_attributes()
            .with_title("geosketch")
            .with_inner_size(winit::dpi::LogicalSize::new(self.size[0], self.size[1]))
            .with_min_inner_size(winit::dpi::LogicalSize::new(640, 480));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .context("opening the window")?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(Arc::clone(&window))
            .context("making a drawing surface for the window")?;
        let gpu = Arc::new(Gpu::for_surface(instance, &surface)?);
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = surface_format(&caps).context("the window's surface offers no format")?;
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let ctx = egui::Context::default();
        crate::ui::setup(&ctx);
        let egui = egui_winit::State::new(
            ctx,
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let painter =
            egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let mut app = App::start(self.options.take().unwrap_or_default());
        app.ui_scale = self.ui_scale;
        let proxy = self.proxy.clone();
        app.start_renderer(
            Arc::clone(&gpu),
            Box::new(move || {
                let _ = proxy.send_event(Wake);
            }),
        );
        window.request_redraw();
        Ok(Running {
            window,
            surface,
            config,
            gpu,
            egui,
            painter,
            app,
            hints: PointerHints::default(),
        })
    }

    fn finish(&mut self, event_loop: &ActiveEventLoop) {
        if let Some(mut r) = self.running.take() {
            let keep = !r.app.discard_on_quit;
            r.app.shut_down(keep);
        }
        event_loop.exit();
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let Some(r) = &mut self.running else {
            return;
        };
        let raw = r.egui.take_egui_input(&r.window);
        for e in &raw.events {
            if let egui::Event::Touch { id, .. } = e {
                r.app
                    .touch_kinds
                    .insert(id.0, r.hints.touch_kind(id.0, KindOverride::Auto));
            }
        }
        r.app.mouse_kind = r.hints.mouse_kind();
        // An X11 tablet's pressure and tilt, for the mouse pointer's moves in this input.
        let ppp = egui_winit::pixels_per_point(r.egui.egui_ctx(), &r.window);
        r.app.pen_moves = r
            .hints
            .tablet
            .take_moves()
            .into_iter()
            .map(|([x, y], axes)| {
                (
                    egui::pos2((x / f64::from(ppp)) as f32, (y / f64::from(ppp)) as f32),
                    axes,
                )
            })
            .collect();
        r.app.pen_now = r.hints.tablet.now();
        let ctx = r.egui.egui_ctx().clone();
        let app = &mut r.app;
        let mut output = ctx.run_ui(raw, |ui| crate::ui::app_ui(ui, app));
        let mut textures = std::mem::take(&mut output.textures_delta);
        r.egui
            .handle_platform_output(&r.window, output.platform_output);
        let ppp = output.pixels_per_point;
        let jobs = ctx.tessellate(output.shapes, ppp);
        let (device, queue) = (&r.gpu.device, &r.gpu.queue);
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                r.painter.update_texture(device, queue, id, delta);
            }
        }
        let texture = match r.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                r.surface.configure(device, &r.config);
                r.window.request_redraw();
                None
            }
            _ => {
                r.window.request_redraw();
                None
            }
        };
        if let Some(texture) = texture {
            let view = texture
                .texture
                .create_view(&wgpu::TextureViewDescriptor::default());
            let screen = egui_wgpu::ScreenDescriptor {
                size_in_pixels: [r.config.width, r.config.height],
                pixels_per_point: ppp,
            };
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("egui"),
            });
            let extra = r
                .painter
                .update_buffers(device, queue, &mut encoder, &jobs, &screen);
            {
                let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color {
                                r: 0.93,
                                g: 0.94,
                                b: 0.95,
                                a: 1.0,
                            }),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                let mut pass = pass.forget_lifetime();
                r.painter.render(&mut pass, &jobs, &screen);
            }
            queue.submit(extra.into_iter().chain(std::iter::once(encoder.finish())));
            r.window.pre_present_notify();
            queue.present(texture);
        }
        for id in textures.free.drain() {
            r.painter.free_texture(&id);
        }
        let delay = output
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map_or(Duration::MAX, |v| v.repaint_delay);
        if delay.is_zero() {
            r.window.request_redraw();
            self.next_repaint = None;
        } else if delay < Duration::from_secs(3600) {
            self.next_repaint = Some(Instant::now() + delay);
        } else {
            self.next_repaint = None;
        }
        if r.app.quit {
            self.finish(event_loop);
        }
    }
}

impl ApplicationHandler<Wake> for Shell {
    fn new_events(&mut self, _event_loop: &ActiveEventLoop, cause: StartCause) {
        if let StartCause::ResumeTimeReached { .. } = cause
            && let Some(r) = &self.running
        {
            self.next_repaint = None;
            r.window.request_redraw();
        }
    }

    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match self.start(event_loop) {
            Ok(r) => self.running = Some(r),
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn user_event(&mut self, _event_loop: &ActiveEventLoop, _event: Wake) {
        if let Some(r) = &self.running {
            r.window.request_redraw();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(r) = &mut self.running else {
            return;
        };
        r.hints.observe(&event);
        match &event {
            WindowEvent::CloseRequested => {
                r.app.request_close();
                if r.app.quit {
                    self.finish(event_loop);
                } else {
                    r.window.request_redraw();
                }
                return;
            }
            WindowEvent::Resized(size) => {
                r.config.width = size.width.max(1);
                r.config.height = size.height.max(1);
                r.surface.configure(&r.gpu.device, &r.config);
                r.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                self.redraw(event_loop);
                return;
            }
            WindowEvent::Touch(t)
                if matches!(
                    t.phase,
                    winit::event::TouchPhase::Ended | winit::event::TouchPhase::Cancelled
                ) =>
            {
                // Forget the touch after egui has seen its end.
                let id = t.id;
                let response = r.egui.on_window_event(&r.window, &event);
                r.hints.ended(id);
                if response.repaint {
                    r.window.request_redraw();
                }
                return;
            }
            _ => {}
        }
        let response = r.egui.on_window_event(&r.window, &event);
        if response.repaint {
            r.window.request_redraw();
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        match self.next_repaint {
            Some(t) => event_loop.set_control_flow(ControlFlow::WaitUntil(t)),
            None => event_loop.set_control_flow(ControlFlow::Wait),
        }
    }
}
