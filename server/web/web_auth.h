// Who may see the workshop screen. On loopback without a token file anyone
// on this machine may; otherwise every HTTP request and the WebSocket need
// the access token (Authorization: Bearer, the kerf_token cookie, or
// ?token= on the first URL, which then sets the cookie). Pure functions, so
// the rules are tested without a server.
#pragma once

#include <string>

#include "server/core/status.h"

namespace kerf::web {

// Reads the token file: one line, surrounding whitespace ignored, at least 16
// characters of [A-Za-z0-9._~-] (URL-safe: fits a header, a cookie and a URL
// query unencoded).
Status LoadAccessToken(const std::string& path, std::string* token);

// Compares in time independent of where the strings differ.
bool TokensEqual(const std::string& a, const std::string& b);

// "Authorization: Bearer X" -> "X" ("" when absent or another scheme).
std::string BearerToken(const std::string& authorization_header);

// The host part of a Host header or an Origin URL's authority, lower-cased,
// without the port: "http://LocalHost:8080" -> "localhost", "[::1]:80" -> "::1".
std::string HostOf(const std::string& host_or_origin);

// A browser page from another site must not reach a loopback server through
// the browser (DNS rebinding, cross-site WebSocket): without a token the Host
// must be a loopback name, and a WebSocket's Origin (when sent) must name the
// same host as the Host header.
bool HostAllowed(const std::string& host_header, bool token_required);
bool OriginAllowed(const std::string& origin_header, const std::string& host_header);

}  // namespace kerf::web
