# Swerve in a container: the `swerve` entry point from the project's wheel, as a non-root user.
#
# Build from the project's root (the compose file does this):
#   docker build -f docker/Dockerfile -t swerve .
# Run:
#   docker run --rm swerve --help
#   docker run --rm swerve demo --list

# 1. build the wheel from the source tree
FROM python:3.11-slim AS wheel
WORKDIR /src
RUN python -m pip install --no-cache-dir "build>=1.0"
COPY pyproject.toml README.md ./
COPY companion ./companion
COPY fdm ./fdm
COPY mission ./mission
RUN python -m build --wheel --outdir /dist

# 2. install it into a slim image, without the sources
FROM python:3.11-slim
ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1
COPY --from=wheel /dist /dist
RUN python -m pip install /dist/*.whl && rm -rf /dist \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin swerve \
    && mkdir -p /logs && chown swerve:swerve /logs
USER swerve
WORKDIR /home/swerve
VOLUME ["/logs"]
ENTRYPOINT ["swerve"]
CMD ["--help"]
