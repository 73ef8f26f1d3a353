/*---------------------------------------------------------------------------*\
  erosim: exchange with the Python coupler (see PROTOCOL.md in this folder)
\*---------------------------------------------------------------------------*/

#include "couplerLink.H"
#include "error.H"
#include "OSspecific.H"
#include "IFstream.H"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <thread>
#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>

// * * * * * * * * * * * * * * * * Helpers * * * * * * * * * * * * * * * * * //

namespace
{
    constexpr char magic[4] = {'E', 'R', 'S', 'M'};
    constexpr size_t headerSize = 24;
    constexpr uint64_t protocolMaxPayload = uint64_t(1) << 31;

    // The header is little-endian; so is every machine OpenFOAM v1912 targets here.

    double now()
    {
        using namespace std::chrono;
        return duration<double>(steady_clock::now().time_since_epoch()).count();
    }
}


const char* Foam::ibm::kindName(uint32_t kind)
{
    switch (kind)
    {
        case HELLO: return "HELLO";
        case MARKERS: return "MARKERS";
        case FORCES: return "FORCES";
        case STOP: return "STOP";
        case ERROR: return "ERROR";
        case BYE: return "BYE";
        case LOADS: return "LOADS";
        case STATE: return "STATE";
        case SAVE: return "SAVE";
        default: return "unknown";
    }
}


// * * * * * * * * * * * * * * * couplerLink * * * * * * * * * * * * * * //

Foam::ibm::couplerLink::couplerLink(scalar timeout)
:
    timeout_(timeout),
    nSent_(0),
    nReceived_(0),
    usable_(true),
    maxPayload_(protocolMaxPayload),
    maxPayloadReason_("the protocol's limit"),
    deadline_(0),
    waited_(0)
{}


Foam::autoPtr<Foam::ibm::couplerLink> Foam::ibm::couplerLink::New
(
    const dictionary& dict
)
{
    const word transport(dict.getOrDefault<word>("transport", "socket"));
    const scalar timeout(dict.getOrDefault<scalar>("timeout", 600));
    if (!(timeout > 0))
    {
        FatalIOErrorInFunction(dict)
            << "coupling timeout " << timeout << ": expected seconds > 0"
            << exit(FatalIOError);
    }
    if (transport == "socket")
    {
        return autoPtr<couplerLink>
        (
            new socketChannel(dict.get<fileName>("address").expand(), timeout)
        );
    }
    if (transport == "file")
    {
        return autoPtr<couplerLink>
        (
            new fileChannel(dict.get<fileName>("directory").expand(), timeout)
        );
    }
    FatalIOErrorInFunction(dict)
        << "coupling transport '" << transport << "': expected socket or file"
        << exit(FatalIOError);
    return nullptr;
}


double Foam::ibm::couplerLink::timeLeft() const
{
    const double left = deadline_ - now();
    return left > 0 ? left : 0;
}


void Foam::ibm::couplerLink::setMaxPayload
(
    uint64_t bytes,
    const std::string& reason
)
{
    maxPayload_ = std::min(bytes, protocolMaxPayload);
    maxPayloadReason_ = reason;
}


std::string Foam::ibm::couplerLink::lastFrame() const
{
    return "frame " + std::to_string(nReceived_) + " from the coupler";
}


void Foam::ibm::couplerLink::send
(
    uint32_t kind,
    const std::vector<char>& payload
)
{
    char header[headerSize];
    const uint32_t version = protocolVersion, reserved = 0;
    const uint64_t length = payload.size();
    std::memcpy(header, magic, 4);
    std::memcpy(header + 4, &version, 4);
    std::memcpy(header + 8, &kind, 4);
    std::memcpy(header + 12, &reserved, 4);
    std::memcpy(header + 16, &length, 8);
    writeFrame(header, payload);
    ++nSent_;
}


uint32_t Foam::ibm::couplerLink::receive(std::vector<char>& payload)
{
    // One deadline for the whole frame: a peer that trickles bytes, or announces more
    // than it sends, times out like one that sends nothing
    deadline_ = now() + timeout_;
    const std::string frame("frame " + std::to_string(nReceived_ + 1));
    const double waitStart = now();
    beginFrame();
    char header[headerSize];
    readExact(header, headerSize, ("header of " + frame).c_str());
    waited_ += now() - waitStart;
    if (std::memcmp(header, magic, 4) != 0)
    {
        std::string got(header, 4);
        for (char& c : got) { if (c < 32 || c > 126) c = '?'; }
        fail("received a frame without the magic 'ERSM' (got '" + got + "', " + frame
            + " from the coupler): the peer is not an erosim coupler or the stream is corrupt");
    }
    uint32_t version, kind;
    uint64_t length;
    std::memcpy(&version, header + 4, 4);
    std::memcpy(&kind, header + 8, 4);
    std::memcpy(&length, header + 16, 8);
    if (version != protocolVersion)
    {
        fail("protocol version mismatch: the peer speaks version "
            + std::to_string(version) + ", this fvOption speaks version "
            + std::to_string(protocolVersion) + "; rebuild both from one erosim checkout");
    }
    if (kind < HELLO || kind > SAVE)
    {
        fail(frame + " from the coupler has the unknown message kind " + std::to_string(kind));
    }
    if (length > maxPayload_)
    {
        // Refused unread: nothing is allocated for what a peer merely announces
        fail(std::string(kindName(kind)) + " " + frame + " from the coupler announces "
            + std::to_string(length)
            + " payload bytes, more than the " + std::to_string(maxPayload_)
            + " this fluid expects (" + maxPayloadReason_ + ")");
    }
    payload.resize(length);
    if (length)
    {
        readExact
        (
            payload.data(),
            length,
            (std::string(kindName(kind)) + " payload of " + frame).c_str()
        );
    }
    endFrame();
    ++nReceived_;
    if (kind == ERROR)
    {
        usable_ = false;
        std::string text(payload.begin(), payload.end());
        for (char& c : text) { if (c == '\0') c = '?'; }
        FatalErrorInFunction
            << "erosim exchange: the coupler reported an error: " << text.c_str()
            << exit(FatalError);
    }
    return kind;
}


void Foam::ibm::couplerLink::fail(const std::string& message)
{
    if (usable_)
    {
        usable_ = false;
        const std::string text("fluid (immersedBoundaryForce): " + message);
        try { send(ERROR, std::vector<char>(text.begin(), text.end())); } catch (...) {}
    }
    FatalErrorInFunction
        << "erosim exchange over " << describe().c_str() << ": " << message.c_str()
        << exit(FatalError);
    std::abort();  // not reached
}


// * * * * * * * * * * * * * * * socketChannel  * * * * * * * * * * * * * * //

Foam::ibm::socketChannel::socketChannel(const fileName& address, scalar timeout)
:
    couplerLink(timeout),
    fd_(-1),
    address_(address)
{
    // A coupler that vanishes must not kill us with SIGPIPE: we report it instead.
    std::signal(SIGPIPE, SIG_IGN);
    sockaddr_un addr;
    std::memset(&addr, 0, sizeof(addr));
    addr.sun_family = AF_UNIX;
    if (address_.size() >= sizeof(addr.sun_path))
    {
        FatalErrorInFunction
            << "socket path " << address_ << " is longer than "
            << sizeof(addr.sun_path) - 1 << " characters: use a shorter path"
            << exit(FatalError);
    }
    std::strncpy(addr.sun_path, address_.c_str(), sizeof(addr.sun_path) - 1);

    const double deadline = now() + timeout_;
    while (true)
    {
        fd_ = ::socket(AF_UNIX, SOCK_STREAM, 0);
        if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0)
        {
            break;
        }
        ::close(fd_);
        fd_ = -1;
        if (now() > deadline)
        {
            FatalErrorInFunction
                << "erosim exchange: no coupler listening on " << address_
                << " after " << timeout_ << " s (" << std::strerror(errno)
                << "): start the coupler first, or check coupling.address"
                << exit(FatalError);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    timeval tv;
    tv.tv_sec = long(timeout_);
    tv.tv_usec = long((timeout_ - tv.tv_sec)*1e6);
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    ::setsockopt(fd_, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
    // Large buffers: a window's markers (about 60 bytes each) pass in few system calls.
    const int bufferSize = 8 << 20;
    ::setsockopt(fd_, SOL_SOCKET, SO_SNDBUF, &bufferSize, sizeof(bufferSize));
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &bufferSize, sizeof(bufferSize));
}


Foam::ibm::socketChannel::~socketChannel()
{
    if (fd_ >= 0)
    {
        ::close(fd_);
    }
}


std::string Foam::ibm::socketChannel::describe() const
{
    return "socket " + address_;
}


void Foam::ibm::socketChannel::writeFrame
(
    const char* header,
    const std::vector<char>& payload
)
{
    const char* parts[2] = {header, payload.data()};
    const size_t sizes[2] = {headerSize, payload.size()};
    for (int i = 0; i < 2; ++i)
    {
        size_t done = 0;
        while (done < sizes[i])
        {
            const ssize_t n = ::send(fd_, parts[i] + done, sizes[i] - done, MSG_NOSIGNAL);
            if (n <= 0)
            {
                if (n < 0 && errno == EINTR) continue;
                usable_ = false;
                fail(std::string("sending failed: the coupler has gone (")
                    + std::strerror(errno) + ")");
            }
            done += size_t(n);
        }
    }
}


void Foam::ibm::socketChannel::readExact(char* buf, size_t n, const char* what)
{
    size_t done = 0;
    while (done < n)
    {
        const double left = timeLeft();
        pollfd ready;
        ready.fd = fd_;
        ready.events = POLLIN;
        ready.revents = 0;
        const int nReady =
            left > 0 ? ::poll(&ready, 1, int(std::min(std::ceil(left*1e3), 2e9))) : 0;
        if (nReady < 0)
        {
            if (errno == EINTR) continue;
            usable_ = false;
            fail(std::string("receiving failed (poll): ") + std::strerror(errno));
        }
        if (nReady == 0)
        {
            fail(std::string("no ") + what + " from the coupler within the timeout of "
                + Foam::name(timeout_) + " s (" + std::to_string(done) + " of "
                + std::to_string(n) + " bytes arrived)");
        }
        const ssize_t got = ::recv(fd_, buf + done, n - done, 0);
        if (got == 0)
        {
            usable_ = false;
            fail(std::string("the coupler closed the connection while the fluid waited for the ")
                + what + " ("+ std::to_string(done) + " of " + std::to_string(n)
                + " bytes arrived)");
        }
        if (got < 0)
        {
            if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
            usable_ = false;
            if (errno == ECONNRESET || errno == EPIPE)
            {
                // the coupler died with our frames unread in its socket
                fail(std::string("receiving failed: the coupler has gone (")
                    + std::strerror(errno) + ") while the fluid waited for the " + what);
            }
            fail(std::string("receiving failed: ") + std::strerror(errno));
        }
        done += size_t(got);
    }
}


// * * * * * * * * * * * * * * * * fileChannel * * * * * * * * * * * * * * * //

Foam::ibm::fileChannel::fileChannel(const fileName& dir, scalar timeout)
:
    couplerLink(timeout),
    dir_(dir),
    inPos_(0)
{
    if (!isDir(dir_))
    {
        mkDir(dir_);
    }
    std::ofstream pid((dir_/"fluid.pid").c_str());
    pid << ::getpid() << "\n";
}


std::string Foam::ibm::fileChannel::describe() const
{
    return "file buffers in " + dir_;
}


bool Foam::ibm::fileChannel::peerAlive() const
{
    std::ifstream in((dir_/"coupler.pid").c_str());
    long pid = 0;
    if (!(in >> pid) || pid <= 0)
    {
        return true;  // not watched: rely on the timeout
    }
    return ::kill(pid_t(pid), 0) == 0 || errno == EPERM;
}


void Foam::ibm::fileChannel::writeFrame
(
    const char* header,
    const std::vector<char>& payload
)
{
    const fileName target(dir_/("fluid_to_coupler." + std::to_string(nSent_) + ".frame"));
    const fileName tmp(target + ".tmp");
    {
        std::ofstream out(tmp.c_str(), std::ios::binary);
        out.write(header, std::streamsize(headerSize));
        out.write(payload.data(), std::streamsize(payload.size()));
        if (!out)
        {
            usable_ = false;
            fail("cannot write " + tmp);
        }
    }
    if (std::rename(tmp.c_str(), target.c_str()) != 0)
    {
        usable_ = false;
        fail("cannot rename " + tmp + " to " + target);
    }
}


void Foam::ibm::fileChannel::beginFrame()
{
    const fileName source
    (
        dir_/("coupler_to_fluid." + std::to_string(nReceived_) + ".frame")
    );
    while (!isFile(source))
    {
        if (!peerAlive())
        {
            usable_ = false;
            fail("the coupler process (" + dir_/"coupler.pid" + ") has gone");
        }
        if (timeLeft() <= 0)
        {
            fail("no frame " + source + " within the timeout of "
                + Foam::name(timeout_) + " s");
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    // A file longer than any frame this fluid accepts is refused unread
    const off_t size = Foam::fileSize(source);
    if (size < 0 || uint64_t(size) > headerSize + maxPayload_)
    {
        std::remove(source.c_str());
        fail("frame file " + source + " has " + std::to_string(size) + " bytes, more than "
            + "the header and the " + std::to_string(maxPayload_)
            + " payload bytes this fluid expects (" + maxPayloadReason_ + ")");
    }
    std::ifstream in(source.c_str(), std::ios::binary);
    inbox_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    inPos_ = 0;
    std::remove(source.c_str());
}


void Foam::ibm::fileChannel::readExact(char* buf, size_t n, const char* what)
{
    if (inPos_ + n > inbox_.size())
    {
        fail(std::string("frame file ended early while reading the ") + what + " ("
            + std::to_string(inbox_.size() - inPos_) + " of " + std::to_string(n)
            + " bytes there)");
    }
    std::memcpy(buf, inbox_.data() + inPos_, n);
    inPos_ += n;
}


void Foam::ibm::fileChannel::endFrame()
{
    if (inPos_ != inbox_.size())
    {
        fail("frame file " + std::to_string(nReceived_ + 1) + " from the coupler has "
            + std::to_string(inbox_.size() - inPos_) + " bytes after its payload");
    }
}


// ************************************************************************* //
