# One image for web, worker and migrations.
FROM python:3.11-slim
RUN apt-get update && apt-get install -y --no-install-recommends nodejs npm libseccomp2 && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY . .
RUN pip install --no-cache-dir -c constraints.txt -e . flower \
    && cd frontend && npm ci --no-audit --no-fund && npm run build
ENV LEARNINGFLOW_DATA_DIR=/data
EXPOSE 8000
