/* A stand-in for InterSense's libisense.so: the same entry points and structures as isense.h
 * (32-bit DWORD/LONG/Bool as in its types.h), driven by a fake head turning at 0.5 rad/s.
 * Built by tests/sensors/test_isense.py with gcc into a temporary directory. */
#include <math.h>
#include <stddef.h>

typedef unsigned char BYTE;
typedef unsigned short WORD;
typedef unsigned int DWORD;
typedef int LONG;
typedef int Bool;
typedef void *Hwnd;
typedef int ISD_TRACKER_HANDLE;

#define ISD_MAX_STATIONS 8
#define ISD_MAX_BUTTONS 8
#define ISD_MAX_CHANNELS 10
#define ISD_MAX_AUX_INPUTS 4
#define ISD_QUATERNION 2

typedef struct {
    DWORD ID; Bool State; Bool Compass; LONG InertiaCube; DWORD Enhancement; DWORD Sensitivity;
    DWORD Prediction; DWORD AngleFormat; Bool TimeStamped; Bool GetInputs; Bool GetEncoderData;
    Bool bReserved1; DWORD CoordFrame; DWORD AccelSensitivity; DWORD dwReserved3;
    DWORD dwReserved4; float TipOffset[3]; float fReserved4; Bool GetCameraData;
    Bool GetAuxInputs; Bool bReserved3; Bool bReserved4;
} ISD_STATION_INFO_TYPE;

typedef struct {
    BYTE TrackingStatus; BYTE NewData; BYTE CommIntegrity; BYTE bReserved3;
    float Orientation[4]; float Position[3]; float TimeStamp;
    Bool ButtonState[ISD_MAX_BUTTONS]; short AnalogData[ISD_MAX_CHANNELS];
    BYTE AuxInputs[ISD_MAX_AUX_INPUTS]; LONG lReserved2; LONG lReserved3; LONG lReserved4;
    DWORD dwReserved1; DWORD dwReserved2; DWORD dwReserved3; DWORD dwReserved4;
    float StillTime; float fReserved2; float fReserved3; float fReserved4;
} ISD_STATION_STATE_TYPE;

typedef struct { ISD_STATION_STATE_TYPE Station[ISD_MAX_STATIONS]; } ISD_TRACKING_DATA_TYPE;

static int calls = 0, open_handles = 0, unplugged = 0;
static DWORD angle_format = 1;
static DWORD prediction = 0;

ISD_TRACKER_HANDLE ISD_OpenTracker(Hwnd parent, DWORD port, Bool info, Bool verbose) {
    (void)parent; (void)info; (void)verbose;
    if (port == 99) return -1; /* "no tracker on this port" */
    unplugged = 0;
    calls = 0;
    open_handles++;
    return 1;
}

Bool ISD_CloseTracker(ISD_TRACKER_HANDLE h) { (void)h; open_handles--; return 1; }

Bool ISD_GetStationConfig(ISD_TRACKER_HANDLE h, ISD_STATION_INFO_TYPE *s, WORD id, Bool v) {
    (void)h; (void)v;
    s->ID = id; s->State = 1; s->AngleFormat = angle_format; s->Prediction = prediction;
    return 1;
}

Bool ISD_SetStationConfig(ISD_TRACKER_HANDLE h, ISD_STATION_INFO_TYPE *s, WORD id, Bool v) {
    (void)h; (void)id; (void)v;
    angle_format = s->AngleFormat;
    prediction = s->Prediction;
    return 1;
}

/* yaw(t) = 0.5 t (NED: clockwise seen from above), W X Y Z; Euler degrees otherwise */
Bool ISD_GetTrackingData(ISD_TRACKER_HANDLE h, ISD_TRACKING_DATA_TYPE *d) {
    (void)h;
    if (unplugged) return 0;
    calls++;
    float t = 0.01f * (float)calls, yaw = 0.5f * t;
    ISD_STATION_STATE_TYPE *st = &d->Station[0];
    st->TrackingStatus = 255;
    st->NewData = 1;
    if (angle_format == ISD_QUATERNION) {
        st->Orientation[0] = cosf(yaw / 2); st->Orientation[1] = 0.0f;
        st->Orientation[2] = 0.0f; st->Orientation[3] = sinf(yaw / 2);
    } else {
        st->Orientation[0] = yaw * 57.29578f; st->Orientation[1] = 0; st->Orientation[2] = 0;
        st->Orientation[3] = 0;
    }
    st->TimeStamp = t;
    st->StillTime = 0.0f;
    return 1;
}

void stub_unplug(void) { unplugged = 1; }
int stub_open_handles(void) { return open_handles; }
int stub_prediction(void) { return (int)prediction; }

/* the layout the binding must match */
void stub_layout(int *out) {
    out[0] = (int)sizeof(ISD_STATION_STATE_TYPE);
    out[1] = (int)offsetof(ISD_STATION_STATE_TYPE, TimeStamp);
    out[2] = (int)offsetof(ISD_STATION_STATE_TYPE, StillTime);
    out[3] = (int)sizeof(ISD_STATION_INFO_TYPE);
    out[4] = (int)offsetof(ISD_STATION_INFO_TYPE, AngleFormat);
    out[5] = (int)sizeof(ISD_TRACKING_DATA_TYPE);
}
